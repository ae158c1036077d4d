"""The binary step frame of heli-link, for the host and the Python clients.

The layout is specified once, in the module doc of src/link/protocol.rs
(*Framing* and *Step*); this module packs and unpacks it and does not
repeat the specification.
"""

import struct

FRAME_MARK = 0x00
STEP_REQUEST = 0x73  # "s"
STEP_REPLY = 0x53  # "S"
HEADER = struct.Struct("<BBI")
REQUEST = struct.Struct("<BBIQ4d")
REQUEST_PAYLOAD_BYTES = REQUEST.size - HEADER.size


def reply_struct(n_fields):
    """The reply frame for `n_fields` state values: header, k, t_s, state."""
    return struct.Struct("<BBIQd%dd" % n_fields)


def reply_payload_bytes(n_fields):
    return 16 + 8 * n_fields


def pack_request(k, commands):
    return REQUEST.pack(FRAME_MARK, STEP_REQUEST, REQUEST_PAYLOAD_BYTES, k, *commands)


def read_frame(rfile):
    """One whole frame from a buffered binary stream, or b"" at EOF before
    it; a JSON line (an error reply) if the message is not a frame."""
    head = rfile.read(1)
    if head != bytes([FRAME_MARK]):
        return head + rfile.readline() if head else b""
    head += rfile.read(HEADER.size - 1)
    if len(head) < HEADER.size:
        return head
    _, _, n = HEADER.unpack(head)
    return head + rfile.read(n)


def unpack_reply(frame):
    """(k, t_s, state) of a reply frame; ValueError if it is not one."""
    if len(frame) < HEADER.size:
        raise ValueError(f"{len(frame)} bytes, not a frame: {frame[:60]!r}")
    mark, kind, n = HEADER.unpack_from(frame)
    if mark != FRAME_MARK or kind != STEP_REPLY or n != len(frame) - HEADER.size or n < 16 or n % 8:
        raise ValueError(f"not a step reply frame: {frame[:60]!r}")
    values = struct.unpack_from("<Qd%dd" % ((n - 16) // 8), frame, HEADER.size)
    return values[0], values[1], list(values[2:])
