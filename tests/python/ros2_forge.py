"""Forged RTPS traffic for skyshow's DDS tests (docs/ROS2.md, "Trust").

  ros2_forge.py datafrag SIZE COUNT   DATA_FRAGs to the discovery multicast
                                      group whose sample size claims SIZE bytes

Each packet is about 1 KB: an RTPS header and one DATA_FRAG from the
participant-discovery writer to its reader, first fragment of a sample of
SIZE bytes, each with its own sequence number.
"""

import socket
import struct
import sys
import time

SPDP_WRITER = bytes([0, 1, 0, 0xC2])
SPDP_READER = bytes([0, 1, 0, 0xC7])
DISCOVERY_GROUP = ("239.255.0.1", 7400)  # domain 0


def datafrag(sample_size, sn, fragment=1024):
    payload = b"\0" * fragment
    body = struct.pack("<HH", 0, 28) + SPDP_READER + SPDP_WRITER
    body += struct.pack("<iI", 0, sn)
    body += struct.pack("<IHHI", 1, 1, fragment, sample_size)
    body += payload
    sub = struct.pack("<BBH", 0x16, 0x01, len(body)) + body
    return b"RTPS" + bytes([2, 3, 1, 16]) + bytes(range(1, 13)) + sub


if __name__ == "__main__":
    if sys.argv[1] != "datafrag":
        sys.exit("unknown command")
    size, count = int(sys.argv[2]), int(sys.argv[3])
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
    for sn in range(1, count + 1):
        s.sendto(datafrag(size, sn), DISCOVERY_GROUP)
        time.sleep(0.01)
    print(count)
