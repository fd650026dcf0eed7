#!/usr/bin/env python3
"""Test of scripts/compare_outputs.py on trees it makes itself (in the folder given, or a temporary one).

Usage: compare_outputs_test.py SCRIPTS_DIR [WORK_DIR]
Exits 0 when every case holds, 1 naming the first that does not.
"""

import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib


def chunk(kind, body):
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def png(width, height, pixels, filter_type, level, extra=b""):
    """An 8-bit gray PNG of `pixels` (bytes, row-major), every row with the given filter (0 or 1)."""
    rows = []
    for y in range(height):
        row = pixels[y * width:(y + 1) * width]
        if filter_type == 1:
            row = bytes([row[0]] + [(row[i] - row[i - 1]) & 0xFF for i in range(1, width)])
        rows.append(bytes([filter_type]) + row)
    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + extra +
            chunk(b"IDAT", zlib.compress(b"".join(rows), level)) + chunk(b"IEND", b""))


def write(root, relative, data):
    path = os.path.join(root, relative)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def make_tree(root, variant):
    """A small output tree; `variant` B differs from A only where two runs legitimately differ."""
    pixels = bytes((x * 7 + y * 3) % 256 for y in range(6) for x in range(9))
    b = variant == "B"
    write(root, "models/model.yaml", f"program: legtrack {'0.2.0' if b else '0.1.0'}\nversion: 1\n"
          f"mass: 61\nsource: {os.path.abspath(root)}/models/in.csv\n")
    write(root, "calibration/report.yaml", "rms: 0.21\nseconds: {solve: %s, total: %s}\n"
          % (("0.9", "1.4") if b else ("0.1", "0.2")))
    write(root, "log.txt", f"started {'2026-12-24T21:00:05Z' if b else '2026-12-24T20:11:00Z'}\n")
    write(root, "angles.csv", "frame,time,knee\n0,0,0.5\n1,0.01,0.25\n")
    write(root, "convert/convert.yaml", f"ik: \"59 frames, 0 flagged; {'1339' if b else '18735'} frames/s\"\n")
    # The calibration's run-to-run jitter: within the default tolerance of calibration/*.yaml.
    write(root, "calibration/rig.yaml", "K: [%s, 656.18]\nk1: -5e-15\n" % ("656.2341592138109" if b else "656.2341592138106"))
    write(root, "picture.png", png(9, 6, pixels, 1 if b else 0, 9 if b else 1,
                                   chunk(b"tIME", b"\x07\xea\x0c\x18\x15\x00\x05") if b else b""))


def run(script, a, b, *options):
    result = subprocess.run([sys.executable, script, a, b, *options], capture_output=True, text=True)
    return result.returncode, result.stdout + result.stderr


def check(condition, message, output):
    if not condition:
        print(f"FAILED: {message}\n--- output of compare_outputs.py:\n{output}", file=sys.stderr)
        sys.exit(1)


def main(argv):
    script = os.path.join(argv[1], "compare_outputs.py")
    work = argv[2] if len(argv) > 2 else tempfile.mkdtemp()
    shutil.rmtree(work, ignore_errors=True)
    a, b = os.path.join(work, "run_a"), os.path.join(work, "run_b")
    make_tree(a, "A")
    make_tree(b, "B")

    code, out = run(script, a, b)
    check(code == 0 and "the trees are the same" in out,
          "two runs differing only in root path, version, times, durations, rates, the calibration's "
          "jitter and PNG encoding are the same", out)

    write(b, "angles.csv", "frame,time,knee\n0,0,0.5\n1,0.01,0.26\n")
    code, out = run(script, a, b)
    check(code == 1 and "angles.csv: differs (text) at line 3" in out, "a changed number is a difference", out)
    make_tree(b, "B")

    write(b, "calibration/report.yaml", "rms: 0.22\nseconds: {solve: 0.9, total: 1.4}\n")
    code, out = run(script, a, b)
    check(code == 1 and "report.yaml: differs (text) at line 1" in out,
          "a changed value beside a duration is a difference", out)
    make_tree(b, "B")

    write(b, "calibration/rig.yaml", "K: [656.2341, 656.18]\nk1: -5e-15\n")
    code, out = run(script, a, b)
    check(code == 1 and "rig.yaml: differs (text) at line 1" in out,
          "a calibrated value changed beyond the run-to-run jitter is a difference", out)
    code, out = run(script, a, b, "--tolerance", "calibration/*.yaml=1e-3")
    check(code == 0, "a tolerance given replaces the default", out)
    make_tree(b, "B")
    code, out = run(script, a, b, "--tolerance", "calibration/*.yaml=0")
    check(code == 1 and "rig.yaml: differs" in out, "tolerance 0 compares the calibration exactly", out)

    pixels = bytearray((x * 7 + y * 3) % 256 for y in range(6) for x in range(9))
    pixels[20] ^= 1
    write(b, "picture.png", png(9, 6, bytes(pixels), 0, 1))
    code, out = run(script, a, b)
    check(code == 1 and "picture.png: differs (image: 1 of 54 pixel bytes)" in out, "a changed pixel is a difference", out)
    make_tree(b, "B")

    os.remove(os.path.join(b, "log.txt"))
    write(b, "extra.txt", "x\n")
    code, out = run(script, a, b)
    check(code == 1 and "only in A: log.txt" in out and "only in B: extra.txt" in out,
          "a missing and an extra file are differences", out)

    code, out = run(script, a, os.path.join(work, "absent"))
    check(code == 2 and "is not a folder" in out, "a missing tree is bad input", out)
    shutil.rmtree(work, ignore_errors=True)
    print("compare_outputs_test: every case holds")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
