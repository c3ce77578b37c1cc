"""The command lines: ``run`` (amb-run: the stack, the fault matrix, the studies) and
``analyze`` (amb-analyze: the papers, the loops, the margins, identification). The
compute they call lives below them (``analysis``, ``stack``, ``engine``)."""
