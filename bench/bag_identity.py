"""Are two runs' bags the same? Every stepped topic message for message, byte for byte
(the serialized CDR), and every diagnostics status (message, values) in order per
status name; the receive times, the header stamps and the interleaving of the
wall-timed reports (the controllers' margins) with the rest are not compared. A refactoring that
keeps every result keeps the default scenario's bag.

  python bench/bag_identity.py RUN_A/bag RUN_B/bag

Prints a line per topic and exits 0 when the two are the same, 1 when not, 2 when a
bag cannot be read.
"""
import argparse
import sys
from collections import defaultdict
from pathlib import Path


def messages(path):
    """{topic: [raw CDR bytes]} and the diagnostics as {name: [(message, values)]}."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    raw, diag = defaultdict(list), defaultdict(list)
    with Reader(Path(path)) as r:
        for c, _, data in r.messages():
            if c.topic.endswith('diagnostics'):
                m = store.deserialize_cdr(data, c.msgtype)
                for s in m.status:
                    diag[s.name].append((s.message, tuple((kv.key, kv.value)
                                                          for kv in s.values)))
            else:
                raw[c.topic].append(bytes(data))
    return raw, diag


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('a', help='the first bag (directory)')
    ap.add_argument('b', help='the second bag (directory)')
    args = ap.parse_args(argv)
    try:
        (ra, da), (rb, db) = messages(args.a), messages(args.b)
    except Exception as e:  # noqa: BLE001 - one line for a bag that cannot be read
        print('bag_identity: %s' % e, file=sys.stderr)
        return 2
    same = True
    for topic in sorted(set(ra) | set(rb)):
        a, b = ra.get(topic, []), rb.get(topic, [])
        ok = a == b
        first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
        print('%-28s %7d %7d  %s' % (topic, len(a), len(b), 'identical' if ok else
                                     'DIFFER from message %d' % first))
        same &= ok
    ok = da == db
    print('%-28s %7d %7d  %s' % ('diagnostics (statuses)', sum(map(len, da.values())),
                                 sum(map(len, db.values())), 'identical' if ok else
                                 'DIFFER: ' + ', '.join(sorted(
                                     k for k in set(da) | set(db) if da.get(k) != db.get(k)))))
    same &= ok
    print('RESULT', 'identical' if same else 'different')
    return 0 if same else 1


if __name__ == '__main__':
    sys.exit(main())
