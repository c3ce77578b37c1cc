"""amb-run --processes: one process per node (the registry's ``child`` nodes), the
recorder in amb-run so that the bag is always closed, and the plant's final report
read from /diagnostics."""
import json
import os
import signal
import subprocess
import time
from pathlib import Path

from amb_ros.entry import command, signals_blocked
from amb_ros.executables import TARGETS
from amb_ros.interfaces import BY_NAME, NAMES, NODE, NODES, PROCESS_NODES, left_out
from amb_ros.cli.run.outputs import params_file
from amb_ros.cli.run.namespace import node_args
from amb_ros.cli.run.inprocess import drain_recorder


def run_processes(cfg, run_dir, bag_dir, monitor, stop, progress, namespace='/', join=()):
    """One process per node; the recorder stays here so that the bag is always closed,
    and so do the nodes of ``join`` that are no child (the Foxglove server).

    A child that exits before the plant finished (crash, kill) stops the run with a
    message naming it. At the end (or on a signal) the plant stops first, then the
    others while the recorder drains what is in flight: no tail is lost.
    Returns (steps, wall_s, fault, k_end, final, kept) (``kept``: what the recorder's bag
    writer was handed, or None).
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from amb_ros.nodes.base import overrides
    from amb_ros.nodes.executor import make_executor
    from amb_ros.nodes.plant import HOLD_ENV
    from amb_ros.nodes.recorder import Recorder

    lockstep = cfg['plant']['mode'] == 'lockstep'
    # the listeners by name (the registry's): a foreign reader of the state cannot open
    # the plant's gate (and those the config names: a user's own node that must see step 0)
    out = left_out(no_monitor=not monitor, no_record=bag_dir is None)
    own = [n.name for n in NODES if n.listens and n.name not in out]
    cfg = {k: dict(v) for k, v in cfg.items()}
    cfg['plant']['min_subscribers'] = len(own)
    declared = [x for x in cfg['plant'].get('listener_nodes', ['']) if x and x not in own]
    cfg['plant']['listener_nodes'] = own + declared
    cfg['plant']['start_settle'] = 0.5
    path = params_file(cfg, run_dir, lockstep)
    names = [n for n in PROCESS_NODES if n not in out]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    rec = None
    here = []                           # nodes of join kept in this process
    children = {}
    fault = None
    k_end = 0
    final = {}
    try:
        ex = make_executor(ctx)
        # the plant's final report (diagnostics) tells the summary how the run ended
        listener = Node('amb_run', namespace=namespace, context=ctx,
                        start_parameter_services=False)
        listen_to_plant_report(listener, final)
        ex.add_node(listener)
        if bag_dir is not None:
            vals = dict(cfg['recorder'], path=str(bag_dir))
            rec = Recorder(context=ctx, parameter_overrides=overrides(vals),
                           cli_args=node_args(namespace))
            ex.add_node(rec)
        for n in join:                  # added nodes that stay here (not a child)
            if not NODE[n].child:
                here.append(NODE[n].load()(context=ctx, parameter_overrides=overrides(cfg[n]),
                                           cli_args=node_args(namespace)))
                ex.add_node(here[-1])

        def start(n, hold=False):
            # a node registered from elsewhere runs its target (module:function);
            # ``hold``: its step 0 waits for a line on its stdin (the plant's StartHold)
            cmd = command(n if n in TARGETS else NODE[n].target,
                          with_parent=True) + node_args(namespace) + [
                '--params-file', str(path)]
            log = open(Path(run_dir) / ('%s.log' % n), 'w')
            with signals_blocked():     # quiet even in the child's interpreter start-up
                children[n] = (subprocess.Popen(
                    cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                    stdin=subprocess.PIPE if hold else subprocess.DEVNULL,
                    env=dict(os.environ, **{HOLD_ENV: 'stdin'}) if hold else None), log)
        # the plant starts with the others, but its step 0 waits for a word on its stdin
        # (nodes.plant.StartHold), given once the recorder has matched every other node's
        # publishers (its own start gate covers its own topics): no early step is lost
        for n in names:
            start(n, hold=n == 'plant')
        if rec is not None:
            others = [s for t, s in rec.subs.items()
                      if BY_NAME[t].owner not in ('', 'plant')]
            t_end = time.monotonic() + cfg['plant']['startup_timeout']
            while time.monotonic() < t_end and stop.signum is None and \
                    any(s.get_publisher_count() < 1 for s in others) and \
                    all(p.poll() is None for p, _ in children.values()):
                ex.spin_once(timeout_sec=0.05)
        go = children['plant'][0].stdin
        try:
            go.write(b'go\n')
            go.close()
        except OSError:                 # the plant has ended already: the loop below says so
            pass
        t0 = time.monotonic()
        dt = cfg['plant']['dt']
        total = int(round(cfg['plant']['duration'] / dt))
        last_k = 0
        state = rec.names.get(NAMES['state']) if rec is not None else None
        while stop.signum is None:
            # record for 50 ms between two looks at the children
            t_look = time.monotonic() + 0.05
            while time.monotonic() < t_look:
                ex.spin_once(timeout_sec=0.01)
            if rec is not None:
                if state in rec.bag.count:
                    last_k = rec.bag.count[state] - 1
                if rec.fault:
                    fault = rec.fault
                    break
            progress(max(last_k, 0), total)
            rc = children['plant'][0].poll()
            if rc is not None:
                if rc != 0:
                    fault = 'node plant %s (see %s/plant.log)' % (death(rc), run_dir)
                break
            dead = [(n, p.returncode) for n, (p, _) in children.items()
                    if n != 'plant' and p.poll() is not None]
            if dead:
                n, rc = dead[0]
                fault = 'node %s %s; stopping the others (see %s/%s.log)' % (
                    n, death(rc), run_dir, n)
                break
        plant = children['plant'][0]
        if plant.poll() is None:            # a signal or a fault elsewhere: plant first
            plant.send_signal(signal.SIGINT)
            try:
                plant.wait(timeout=5)
            except subprocess.TimeoutExpired:
                plant.kill()
        # the loop is over: the others stop while the recorder drains what is in flight
        # (what they still send reaches it before it closes: its destroy drains again)
        for n, (p, _) in children.items():
            if n != 'plant' and p.poll() is None:
                p.send_signal(signal.SIGINT)
        if rec is not None:
            drain_recorder(ex, rec, 0.3, 5.0, k_end=lambda: final.get('step'))
        else:
            t_end = time.monotonic() + 0.5  # the plant's final report
            while time.monotonic() < t_end and 'step' not in final:
                ex.spin_once(timeout_sec=0.05)
        wall = time.monotonic() - t0
        if rec is not None and state in rec.bag.count:
            last_k = rec.bag.count[state] - 1           # after the last drain
        if 'step' in final:
            k_end = int(final['step'])
        elif fault is None and stop.signum is None:
            k_end = total
        else:
            # no word from the plant (killed, or stopped before its report): its last step
            # is not known here, so the summary bounds nothing and counts what the bag holds
            k_end = None
        fault = fault or plant_reported_fault(final)
        return (max(last_k, 0) if k_end is None else k_end, wall, fault, k_end, _final(final),
                rec.bag.kept if rec is not None else None)
    finally:
        for n, (p, log) in children.items():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for n, (p, log) in children.items():
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
            log.close()
        for n in here:
            n.destroy_node()
        if rec is not None:
            rec.destroy_node()
            if rec.fault and not fault:
                stop.late_fault = rec.fault
        rclpy.try_shutdown(context=ctx)


def death(rc):
    """How a child's end is said, in one wording for every node."""
    return 'was killed by signal %d' % -rc if rc < 0 else 'exited with code %d' % rc


def listen_to_plant_report(node, final):
    """Subscribe ``node`` to diagnostics and keep the plant's final report
    (``amb_ros/plant``: its values and message) in the dict ``final``, and the first
    sweep a controller stopped (``injection_stopped``)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from amb_ros.interfaces import CONTROLLERS, sweep_status
    from amb_ros.nodes.base import QOS, TOPICS
    sweeps = {sweep_status(n) for n in CONTROLLERS}
    ERROR = DiagnosticStatus.ERROR

    def on_diag(msg):
        for s in msg.status:
            if s.name == 'amb_ros/plant':
                final.update({kv.key: kv.value for kv in s.values})
                final['message'] = s.message
            elif s.name in sweeps and s.level == ERROR and 'injection_stopped' not in final:
                final['injection_stopped'] = {'t': msg.header.stamp.sec + 1e-9 *
                                              msg.header.stamp.nanosec, 'text': s.message}
    node.create_subscription(DiagnosticArray, TOPICS['diagnostics'], on_diag, QOS)


def plant_reported_fault(final):
    """The plant's final message if it reports a fault, else None."""
    msg = final.get('message', '')
    return msg if msg.startswith(('lockstep fault', 'plant fault', 'start-up')) else None


def _final(report):
    """The plant's final diagnostics values as plant.final() gives them."""
    out = {} if 'positions' not in report else {
        'step': int(report['step']), 'positions': [float(x) for x in
                                                   report['positions'].split()],
        'contact_steps': int(report['contact_steps']),
        'last_contact_step': int(report['last_contact_step']),
        'invalid_commands': int(report.get('invalid_commands', 0)),
        'trips': _trips(report.get('trips', '[]'))}
    if 'injection_stopped' in report:     # a controller's, beside the plant's report
        out['injection_stopped'] = report['injection_stopped']
    return out


def _trips(text):
    """The trips of the plant's final report (JSON), each as control.protection.trip_of
    gives it; [] when it holds none readable (any node may publish on diagnostics)."""
    try:
        trips = json.loads(text[:65536])
    except ValueError:
        return []
    kinds = {'rule': str, 'channel': str, 'value': float, 'limit': float, 't': float,
             'by': str}
    return [t for t in trips if isinstance(t, dict) and all(
        isinstance(t.get(k), (int, float) if typ is float else typ) and not
        isinstance(t.get(k), bool) for k, typ in kinds.items())][:8] \
        if isinstance(trips, list) else []
