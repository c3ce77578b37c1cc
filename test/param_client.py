"""What `ros2 param set` does, from a test: SetParameters requests from a node of its
own Context, spun in a thread of its own, so that the test's thread keeps spinning
the stack under test while a set is served."""
import threading
import time

import rclpy
import yaml
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


def cli_value(text):
    """A ParameterValue as ros2cli builds it from the command line's text (YAML 1.1:
    an unquoted off is the boolean false, 1e16 a string)."""
    v = yaml.safe_load(text)
    pv = ParameterValue()
    if isinstance(v, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, v
    elif isinstance(v, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, v
    elif isinstance(v, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, v
    else:
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, str(v)
    return pv


class ParamClient:
    """``set(node, name, text)`` -> the SetParametersResult, as `ros2 param set` gets it."""

    def __init__(self, namespace='/'):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = Node('param_client', namespace=namespace, context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.clients = {}
        self.stopping = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self.stopping and self.ctx.ok():
            self.ex.spin_once(timeout_sec=0.05)

    def request(self, node, name, text):
        """Send the request; a future of the response."""
        cli = self.clients.get(node)
        if cli is None:
            cli = self.clients[node] = self.node.create_client(SetParameters,
                                                              node + '/set_parameters')
        t_end = time.monotonic() + 60.0
        while not cli.service_is_ready():
            assert time.monotonic() < t_end, 'no parameter service %s' % node
            time.sleep(0.02)
        return cli.call_async(SetParameters.Request(parameters=[
            ParameterMsg(name=name, value=cli_value(text))]))

    def set(self, node, name, text, timeout=120.0):
        fut = self.request(node, name, text)
        t_end = time.monotonic() + timeout
        while not fut.done():
            assert time.monotonic() < t_end, 'no answer from %s within %g s' % (node, timeout)
            time.sleep(0.01)
        return fut.result().results[0]

    def close(self):
        self.stopping = True
        self.thread.join(timeout=10)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
