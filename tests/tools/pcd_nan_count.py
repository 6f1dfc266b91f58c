#!/usr/bin/env python3
"""Counts the points of a PCD file whose z is NaN, independently of seamstream's reader: its own
header parser and its own LZF decoder (from the format's description: a control byte below 32 is a
literal run of control + 1 bytes; otherwise the top 3 bits are a back-reference length - 2 (7 means
one more length byte follows) and the low 5 bits with the next byte the offset - 1).
Prints "points NAN_COUNT ZMIN ZMAX" (the finite z range, as %.9g)."""
import math
import struct
import sys


def lzf_decompress(src, out_len):
    out = bytearray()
    i = 0
    while i < len(src):
        ctrl = src[i]
        i += 1
        if ctrl < 32:
            out += src[i:i + ctrl + 1]
            i += ctrl + 1
        else:
            length = ctrl >> 5
            if length == 7:
                length += src[i]
                i += 1
            ref = len(out) - ((ctrl & 0x1F) << 8) - src[i] - 1
            i += 1
            for k in range(length + 2):  # byte by byte: the reference may overlap what it writes
                out.append(out[ref + k])
    assert len(out) == out_len, (len(out), out_len)
    return bytes(out)


def main(path):
    data = open(path, "rb").read()
    head = {}
    pos = 0
    while True:
        end = data.index(b"\n", pos)
        line = data[pos:end].decode().split()
        pos = end + 1
        if not line or line[0].startswith("#"):
            continue
        head[line[0]] = line[1:]
        if line[0] == "DATA":
            break
    fields, sizes = head["FIELDS"], [int(s) for s in head["SIZE"]]
    counts = [int(c) for c in head.get("COUNT", ["1"] * len(fields))]
    n = int(head["WIDTH"][0]) * int(head.get("HEIGHT", ["1"])[0])
    zi = fields.index("z")
    kind = head["DATA"][0]
    if kind == "binary_compressed":
        csize, usize = struct.unpack_from("<II", data, pos)
        body = lzf_decompress(data[pos + 8:pos + 8 + csize], usize)
        col = sum(sizes[k] * counts[k] * n for k in range(zi))  # field-major
        zs = struct.unpack_from("<%df" % n, body, col)
    elif kind == "binary":
        rec = sum(s * c for s, c in zip(sizes, counts))
        off = sum(sizes[k] * counts[k] for k in range(zi))
        zs = [struct.unpack_from("<f", data, pos + i * rec + off)[0] for i in range(n)]
    else:
        rows = data[pos:].decode().split("\n")
        zs = [float(r.split()[zi]) for r in rows if r.strip()]
    finite = [z for z in zs if not math.isnan(z)]
    print(n, len(zs) - len(finite), "%.9g" % min(finite), "%.9g" % max(finite))


if __name__ == "__main__":
    main(sys.argv[1])
