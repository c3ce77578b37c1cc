"""Raw takes that also give the publisher's GID, for telling the stack's own messages
from foreign ones (the recorder's provenance, ``nodes.tap``).

rclpy 7 (Jazzy) hands a raw take's message info over without the publisher GID (its
dict holds the source and reception times and the two sequence numbers only), though
rcl fills it: ``rcl_take_serialized_message`` writes an ``rmw_message_info_t`` whose
``publisher_gid`` is the GID that ``get_publishers_info_by_topic`` reports for the
publisher (``TopicEndpointInfo.endpoint_gid``). ``GidTake`` calls that rcl function
through ctypes on the rclpy subscription's own handle (rclpy has loaded librcl
already), into one serialized-message buffer that rmw grows when a message needs it.
The layout is the Jazzy one (``RMW_GID_STORAGE_SIZE`` 16); it is checked on the first
message: the GID's implementation identifier must be the rmw's own, else the take
stays rclpy's and gives no GID (``None``), which the recorder reports as "not marked"
rather than guess. About 5 us a take here (rclpy's: 3 to 5 us).
"""
import ctypes
from ctypes import (POINTER, Structure, byref, c_bool, c_char_p, c_int32, c_int64,
                    c_size_t, c_uint8, c_uint64, c_void_p)

GID_SIZE = 16                        # RMW_GID_STORAGE_SIZE (Jazzy)
RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401


class _Gid(Structure):
    _fields_ = [('implementation_identifier', c_char_p), ('data', c_uint8 * GID_SIZE)]


class _Info(Structure):
    _fields_ = [('source_timestamp', c_int64), ('received_timestamp', c_int64),
                ('publication_sequence_number', c_uint64),
                ('reception_sequence_number', c_uint64), ('publisher_gid', _Gid),
                ('from_intra_process', c_bool)]


class _Allocator(Structure):
    _fields_ = [('allocate', c_void_p), ('deallocate', c_void_p), ('reallocate', c_void_p),
                ('zero_allocate', c_void_p), ('state', c_void_p)]


class _Serialized(Structure):        # rcutils_uint8_array_t
    _fields_ = [('buffer', c_void_p), ('buffer_length', c_size_t),
                ('buffer_capacity', c_size_t), ('allocator', _Allocator)]


_LIBS = []


def _libs():
    """(rcl called with the GIL held, rcutils, the rmw's identifier, the rmw's
    ``rmw_get_gid_for_publisher`` or None) or None where they cannot be loaded."""
    if not _LIBS:
        try:
            import rclpy._rclpy_pybind11  # noqa: F401 - loads librcl, librcutils, librmw
            rcl = ctypes.PyDLL('librcl.so')
            rcu = ctypes.CDLL('librcutils.so')
            rcl.rcl_take_serialized_message.restype = c_int32
            rcu.rcutils_get_default_allocator.restype = _Allocator
            rcu.rcutils_uint8_array_init.restype = c_int32
            rcu.rcutils_uint8_array_fini.restype = c_int32
            # rcl's dependencies (librmw_implementation) resolve the rmw's own functions
            rmw = ctypes.CDLL('librcl.so')
            ident = rmw.rmw_get_implementation_identifier
            ident.restype = c_char_p
            _LIBS.append((rcl, rcu, ident(), _gid_of(rcl, rmw)))
        except (OSError, AttributeError, ImportError):
            _LIBS.append(None)
    return _LIBS[0]


def _gid_of(rcl, rmw):
    """``publisher_gid``'s two functions set up once: (rcl's handle of a publisher, rmw's
    GID of it), or None where this rcl or rmw has them not (the takes still work)."""
    try:
        handle, gid_of = rcl.rcl_publisher_get_rmw_handle, rmw.rmw_get_gid_for_publisher
    except AttributeError:
        return None
    handle.restype, handle.argtypes = c_void_p, [c_void_p]
    gid_of.restype, gid_of.argtypes = c_int32, [c_void_p, POINTER(_Gid)]
    return handle, gid_of


def publisher_gid(pub):
    """The GID (16 bytes) of the rclpy publisher ``pub``, as ``get_publishers_info_by_topic``
    reports it (``TopicEndpointInfo.endpoint_gid``): rmw's ``rmw_get_gid_for_publisher``
    on the publisher's own handle. None where it cannot be had (no librcl, another
    layout)."""
    libs = _libs()
    if libs is None or libs[3] is None:
        return None
    _, _, rmw_id, (handle, gid_of) = libs
    try:
        rmw_pub = handle(pub.handle.pointer)
        gid = _Gid()
        if not rmw_pub or gid_of(rmw_pub, byref(gid)) != RCL_RET_OK or \
                gid.implementation_identifier != rmw_id:
            return None
        return bytes(gid.data)
    except (AttributeError, OSError):
        return None


class GidTake:
    """``take()`` -> (raw bytes, reception time [ns], publication sequence number,
    publisher GID (16 bytes) or None), or None when nothing is queued; the same as
    ``sub.handle.take_message(msg_type, True)`` otherwise. ``gids``: whether GIDs are
    given (False: the rmw's layout is not the one expected, or no librcl)."""

    CAPACITY = 1 << 16

    def __init__(self, sub, msg_type):
        self.sub = sub
        self.msg_type = msg_type
        libs = _libs()
        self.gids = libs is not None
        self.checked = False
        if not self.gids:
            return
        self.rcl, self.rcu, self.rmw_id, _ = libs
        self.msg = _Serialized()
        alloc = self.rcu.rcutils_get_default_allocator()
        if self.rcu.rcutils_uint8_array_init(byref(self.msg), self.CAPACITY, byref(alloc)):
            self.gids = False
            return
        self.info = _Info()
        self.args = (c_void_p(sub.handle.pointer), byref(self.msg), byref(self.info), None)
        self._view()
        info = memoryview(self.info).cast('B')
        off = _Info.publisher_gid.offset + _Gid.data.offset
        self.gid_view = info[off:off + GID_SIZE]

    def _view(self):
        self.base = self.msg.buffer
        self.buf = memoryview((ctypes.c_char * self.msg.buffer_capacity).from_address(
            self.base)).cast('B')

    def take(self):
        if not self.gids:
            got = self.sub.handle.take_message(self.msg_type, True)
            if got is None:
                return None
            info = got[1]
            return got[0], info['received_timestamp'], info['publication_sequence_number'], None
        ret = self.rcl.rcl_take_serialized_message(*self.args)
        if ret != RCL_RET_OK:
            if ret != RCL_RET_SUBSCRIPTION_TAKE_FAILED:
                self.rcu.rcutils_reset_error()
            return None
        msg, info = self.msg, self.info
        if msg.buffer != self.base:          # rmw grew the buffer for a large message
            self._view()
        raw = bytes(self.buf[:msg.buffer_length])
        if not self.checked:
            self.checked = True
            if info.publisher_gid.implementation_identifier != self.rmw_id:
                self.close()                 # not the layout expected: no GIDs, rclpy's take
                return raw, info.received_timestamp, None, None
        return (raw, info.received_timestamp, info.publication_sequence_number,
                bytes(self.gid_view))

    def close(self):
        """Free the buffer (the subscription stays the caller's); takes go through rclpy."""
        if self.gids:
            self.gids = False
            self.gid_view.release()
            self.buf.release()
            self.rcu.rcutils_uint8_array_fini(byref(self.msg))

