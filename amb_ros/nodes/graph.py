"""Who may publish on the contract's topics (DESIGN.md section 3), and who does.

``foreign_publishers(node)`` lists the publishers on the stack's topics (in the
node's namespace) that are not the stack's own node for that topic: another
stack in the same namespace, a hand-started node, ``ros2 topic pub``. The entry
script refuses to start beside one; the monitor reports one that appears mid-run.
"""
from amb_ros.interfaces import TOPICS as _CONTRACT
from amb_ros.nodes.base import TOPICS

OWNERS = {t.key: t.owner for t in _CONTRACT if t.owner}     # key -> its one publisher


def _fqn(ns, name):
    return (ns.rstrip('/') + '/' + name) if ns != '/' else '/' + name


UNKNOWN = '_NODE_NAME_UNKNOWN_'          # what the graph says before a node's name arrives


def foreign_publishers(node, ours=None, owners=None, gids=frozenset()):
    """[(topic, publisher node fqn)] on the contract topics of ``node``'s namespace
    whose publisher is not the owner (``ours``: {key: allowed fqn}, a key missing from
    it allows no publisher; default None: the owner node of that name in the same
    namespace); ``owners``: only the topics of these nodes (a split run: the other host
    publishes the rest); ``gids``: publishers (by GID) that are ours whatever their
    name (a stack being built while amb-run looks: nodes.gid_take.publisher_gid)."""
    ns = node.get_namespace()
    out = []
    for key, owner in OWNERS.items():
        if owners is not None and owner not in owners:
            continue
        topic = node.resolve_topic_name(TOPICS[key])
        allowed = _fqn(ns, owner) if ours is None else ours.get(key)
        for info in node.get_publishers_info_by_topic(topic):
            if gids and bytes(info.endpoint_gid) in gids:
                continue
            who = _fqn(info.node_namespace, info.node_name)
            if UNKNOWN in who:
                who = 'a node not yet named (%s)' % UNKNOWN
            if who != allowed:
                out.append((topic, who))
    return sorted(set(out))
