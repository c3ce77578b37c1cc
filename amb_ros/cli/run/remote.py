"""amb-run --nodes without the plant: this host's part of a stack split over hosts."""
import signal
import sys
import time

from amb_ros.config import ConfigError
from amb_ros.cli.run.outputs import EXIT_FAIL, EXIT_OK, EXIT_USAGE
from amb_ros.cli.run.namespace import discovery_wait
from amb_ros.cli.run.inprocess import InProcessStack
from amb_ros.cli.run.processes import listen_to_plant_report, plant_reported_fault


def run_remote(a, path, cfg, stop):
    """The part of a split stack without the plant (``--nodes`` on another host): its
    nodes run until the plant reports that it finished (its final diagnostics), and a
    plant that never appears within its startup timeout, or whose state stops
    arriving for its lockstep timeout, is a named fault (exit 1). No run folder: the
    plant's side writes it."""
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from amb_ros.nodes.base import QOS, TOPICS
    p = cfg['plant']
    here = ', '.join(a.local)
    there = ', '.join(n for n in a.stack_nodes if n not in a.local)
    print('amb-run: %s, nodes %s here (the plant and %s on another host), namespace %s' % (
        path, here, there.replace('plant, ', '') or 'nothing else', a.namespace), flush=True)
    try:
        st = InProcessStack(cfg, None, 'monitor' in a.local, only=a.local,
                            namespace=a.namespace)
    except (ConfigError, ValueError) as e:
        print('amb-run: %s' % e, file=sys.stderr)
        return EXIT_USAGE
    final = {}
    seen = {'t': None, 'k': -1}
    fault = None
    t_start = time.monotonic()
    try:
        watch = Node('amb_run_%s' % '_'.join(sorted(a.local))[:40], namespace=a.namespace,
                     context=st.ctx, start_parameter_services=False)

        def on_state(raw):
            seen['t'] = time.monotonic()
            seen['k'] += 1
        watch.create_subscription(JointState, TOPICS['state'], on_state, QOS, raw=True)
        listen_to_plant_report(watch, final)
        st.ex.add_node(watch)
        # the plant waits startup_timeout for its listeners: wait that and a margin
        first = p['startup_timeout'] + 2.0 * discovery_wait() + 5.0
        while stop.signum is None and st.ctx.ok():
            st.spin_once(0.05)
            fault = st.fault()
            if fault or 'step' in final:
                break
            now = time.monotonic()
            if seen['t'] is None and now - t_start > first:
                fault = ('no plant: nothing on %s for %.0f s (the nodes %s were expected on '
                         'another host with the same ROS_DOMAIN_ID and namespace)' % (
                             watch.resolve_topic_name(TOPICS['state']), first, there))
                break
            if seen['t'] is not None and now - seen['t'] > p['lockstep_timeout'] + 1.0:
                fault = ('the plant stopped publishing %s %.1f s ago after %d messages (its '
                         'host left or the link is down): stopping %s' % (
                             watch.resolve_topic_name(TOPICS['state']), now - seen['t'],
                             seen['k'] + 1, here))
                break
        if 'step' in final and fault is None:
            # the plant's final report can overtake its last measurement: answer it too
            last_ns = int(final['step']) * int(round(p['dt'] * 1e9))
            ctls = [st.nodes[n] for n in ('axial_controller', 'radial_controller')
                    if n in st.nodes]
            t_end = time.monotonic() + 2.0
            while time.monotonic() < t_end and any((c.gate.last or -1) < last_ns
                                                   for c in ctls):
                st.spin_once(0.02)
    finally:
        st.close()
    msg = final.get('message', '')
    if fault is None and plant_reported_fault(final):
        fault = 'the plant reported: ' + msg
    if stop.signum is not None:
        print('amb-run: stopped by %s' % signal.Signals(stop.signum).name, file=sys.stderr)
        return 128 + stop.signum
    if fault:
        print('amb-run: %s' % fault, file=sys.stderr)
        return EXIT_FAIL
    print('amb-run: %s done: the plant finished at step %s (%s); its host has the run '
          'folder' % (here, final.get('step', '?'), msg or 'finished'), flush=True)
    return EXIT_OK
