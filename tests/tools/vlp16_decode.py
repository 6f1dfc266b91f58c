#!/usr/bin/env python3
"""Decodes the VLP-16 data packets of a classic pcap file, written from the VLP-16 user manual
(section 9, "Data packet format" and "Precision azimuth calculation") and independent of
seamstream's decoder: 12 data blocks of 100 bytes (flag 0xFFEE, azimuth in 0.01 degree, 32
returns of distance in 2 mm units and reflectivity), two firing sequences a block, laser k of a
sequence firing k x 2.304 us after its start and sequences 55.296 us apart; each return's azimuth
is interpolated over the block's azimuth gap; x = R cos(w) sin(a), y = R cos(w) cos(a), z = R sin(w).
Prints one line a return: "x y z reflectivity" in millimetres (nan for no return)."""
import math
import struct
import sys

ELEVATION = [-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15]


def udp_payloads(path):
    data = open(path, "rb").read()
    magic = struct.unpack_from("<I", data, 0)[0]
    assert magic == 0xA1B2C3D4, "little-endian microsecond pcap expected"
    off = 24
    while off + 16 <= len(data):
        _, _, incl, _ = struct.unpack_from("<IIII", data, off)
        frame = data[off + 16:off + 16 + incl]
        off += 16 + incl
        if len(frame) < 42 or frame[12:14] != b"\x08\x00" or frame[23] != 17:
            continue
        ihl = (frame[14] & 0x0F) * 4
        udp = 14 + ihl
        dport = struct.unpack_from(">H", frame, udp + 2)[0]
        yield dport, frame[udp + 8:]


def decode(payload, out):
    az = [struct.unpack_from("<H", payload, 100 * b + 2)[0] for b in range(12)]
    for b in range(12):
        nxt = b + 1 if b < 11 else b
        prv = b if b < 11 else b - 1
        gap = (az[nxt] - az[prv]) % 36000
        for seq in range(2):
            for laser in range(16):
                t = seq * 55.296 + laser * 2.304
                a = (az[b] + gap * t / 110.592) % 36000
                dist, refl = struct.unpack_from("<HB", payload, 100 * b + 4 + 3 * (16 * seq + laser))
                if dist == 0:
                    out.write("nan nan nan %d\n" % refl)
                    continue
                r = dist * 2.0
                w = math.radians(ELEVATION[laser])
                alpha = math.radians(a / 100.0)
                out.write("%.4f %.4f %.4f %d\n" % (r * math.cos(w) * math.sin(alpha), r * math.cos(w) * math.cos(alpha),
                                                   r * math.sin(w), refl))


def main(path):
    for port, payload in udp_payloads(path):
        if port == 2368 and len(payload) == 1206:
            decode(payload, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
