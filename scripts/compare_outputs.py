#!/usr/bin/env python3
"""Compares two output trees file by file, e.g. two runs of the demo (legtrack-run pipelines/demo.yaml).

Usage: compare_outputs.py A B [--show N] [--tolerance GLOB=REL]...

The trees must hold the same files. A file is the same when its bytes are equal, or else
  - text (UTF-8 without NUL bytes): when equal line by line after normalising what legitimately
    differs between two runs: each tree's own root path (as given and resolved) becomes <OUT>, the
    program version in "legtrack X.Y.Z" becomes <version>, date-times become <time>, this machine's
    host name becomes <host>, the values of duration fields (YAML keys `seconds`, `duration_s`,
    `elapsed`, `wall_time`, `runtime`) become <duration>, and measured rates ("18735 frames/s")
    become <rate>; in files matching a tolerance's glob (relative path) numbers then count as equal
    within that relative tolerance (or 1e-12 absolute), the rest of the line exactly;
  - PNG: when the decoded pixels (size, bit depth, colour type, palette and pixel rows) are equal,
    whatever the compression, filters or ancillary chunks (8- and 16-bit, not interlaced; an
    interlaced PNG is compared by its bytes only).
Default tolerance: the camera calibration's outputs (calibration/*.yaml: rig, report; calibration_compare/*.yaml)
within 1e-8. Two runs of the same build differ there by up to 4e-9 (the initial RMS) and 1e-10
(the calibrated values): the calibration solves on every core, and its sums add in thread order
(with one thread two runs are byte-identical). Every other file of the demo is byte-identical
from run to run. --tolerance replaces the default (GLOB=0: exact).

A pipeline run folder's bookkeeping (a tree holding .legtrack-run) is left out: its runner's own
folder (.legtrack-run: locks and cached hashes), Snakemake's (.snakemake, Snakefile), run.yaml (what the last invocation did, and when), the report (report/) and the stage
logs (log.txt: timings); each stage's stamp (stage.yaml) is compared like any file.

Prints each difference (the first differing line of a text file) and a summary; exits 0 when the
trees are the same, 1 when they differ, 2 on bad arguments.
"""

import argparse
import fnmatch
import os
import re
import socket
import struct
import sys
import zlib

TIME = re.compile(r"\d{4}-\d\d-\d\d[T ]\d\d:\d\d(:\d\d(\.\d+)?)?(Z|[+-]\d\d:?\d\d)?")
VERSION = re.compile(r"\blegtrack \d+\.\d+\.\d+\S*")
# A YAML key whose value is a measured run time: the whole value (scalar or flow mapping) goes.
DURATION = re.compile(r"^(\s*(- )?(seconds|duration_s|elapsed|elapsed_s|wall_time|runtime)\s*:).*$")
RATE = re.compile(r"\b\d+(\.\d+)? (frames|samples|iterations|images)/s\b")
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
ABSOLUTE_TOLERANCE = 1e-12
DEFAULT_TOLERANCES = [("calibration/*.yaml", 1e-8), ("calibration_compare/*.yaml", 1e-8)]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def list_files(root):
    """Relative paths of every file below root, sorted."""
    found = []
    run_folder = os.path.isdir(os.path.join(root, ".legtrack-run"))
    for folder, dirs, files in os.walk(root):
        top = os.path.normpath(folder) == os.path.normpath(root)
        if run_folder and top:
            dirs[:] = [d for d in dirs if d not in (".legtrack-run", ".snakemake", "report")]
        dirs.sort()
        stage_folder = run_folder and "stage.yaml" in files
        for name in files:
            if (stage_folder and name == "log.txt") or (run_folder and top and name in ("run.yaml", "Snakefile")):
                continue
            found.append(os.path.relpath(os.path.join(folder, name), root))
    return sorted(found)


def read(path):
    with open(path, "rb") as f:
        return f.read()


def as_text(data):
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def normaliser(root):
    """A function that normalises one line of a text file of the tree at `root`."""
    roots = sorted({os.path.abspath(root), os.path.realpath(root), root.rstrip("/")},
                   key=len, reverse=True)
    host = socket.gethostname()

    def normalise(line):
        for r in roots:
            if r and r != ".":
                line = line.replace(r, "<OUT>")
        line = VERSION.sub("legtrack <version>", line)
        line = TIME.sub("<time>", line)
        line = RATE.sub(r"<rate> \2/s", line)
        if host and len(host) > 2:
            line = line.replace(host, "<host>")
        return DURATION.sub(r"\1 <duration>", line)

    return normalise


def numbers_close(line_a, line_b, tolerance):
    """Whether two lines differ only in numbers, each pair within `tolerance` (relative)."""
    if tolerance <= 0 or NUMBER.sub("#", line_a) != NUMBER.sub("#", line_b):
        return False
    for a, b in zip(NUMBER.findall(line_a), NUMBER.findall(line_b)):
        x, y = float(a), float(b)
        if abs(x - y) > max(ABSOLUTE_TOLERANCE, tolerance * max(abs(x), abs(y))):
            return False
    return True


def compare_text(text_a, text_b, norm_a, norm_b, tolerance=0.0):
    """None when equal after normalising, else a description of the first differing line."""
    lines_a = [norm_a(l) for l in text_a.splitlines()]
    lines_b = [norm_b(l) for l in text_b.splitlines()]
    for number, (a, b) in enumerate(zip(lines_a, lines_b), 1):
        if a != b and not numbers_close(a, b, tolerance):
            return f"line {number}:\n      A: {a[:200]}\n      B: {b[:200]}"
    if len(lines_a) != len(lines_b):
        return f"{len(lines_a)} lines in A, {len(lines_b)} in B"
    return None


def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def unfilter(raw, height, stride, bpp):
    """The pixel rows of a non-interlaced PNG's decompressed data (PNG spec, section 9)."""
    rows = []
    previous = bytearray(stride)
    position = 0
    for _ in range(height):
        kind = raw[position]
        row = bytearray(raw[position + 1:position + 1 + stride])
        position += 1 + stride
        if kind == 1:
            for i in range(bpp, stride):
                row[i] = (row[i] + row[i - bpp]) & 0xFF
        elif kind == 2:
            for i in range(stride):
                row[i] = (row[i] + previous[i]) & 0xFF
        elif kind == 3:
            for i in range(stride):
                left = row[i - bpp] if i >= bpp else 0
                row[i] = (row[i] + ((left + previous[i]) >> 1)) & 0xFF
        elif kind == 4:
            for i in range(stride):
                left = row[i - bpp] if i >= bpp else 0
                up_left = previous[i - bpp] if i >= bpp else 0
                row[i] = (row[i] + paeth(left, previous[i], up_left)) & 0xFF
        elif kind != 0:
            raise ValueError(f"unknown PNG filter type {kind}")
        rows.append(bytes(row))
        previous = row
    return b"".join(rows)


def png_pixels(data):
    """(header, palette, pixel bytes) of a PNG, or None when it is not one this decodes."""
    if not data.startswith(PNG_SIGNATURE):
        return None
    position = len(PNG_SIGNATURE)
    header, palette, idat = None, b"", []
    while position + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[position:position + 8])
        body = data[position + 8:position + 8 + length]
        position += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"PLTE":
            palette = body
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    if header is None:
        return None
    width, height, depth, colour, _, _, interlace = header
    channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}.get(colour)
    if channels is None or interlace != 0:
        return None
    bits = width * channels * depth
    stride = (bits + 7) // 8
    bpp = max(1, channels * depth // 8)
    pixels = unfilter(zlib.decompress(b"".join(idat)), height, stride, bpp)
    return header[:4], palette, pixels


def compare_png(data_a, data_b):
    """'same', or a description of how the images differ."""
    try:
        a, b = png_pixels(data_a), png_pixels(data_b)
    except (ValueError, zlib.error, struct.error, IndexError) as error:
        return f"differs (image; not decoded: {error})"
    if a is None or b is None:
        return "differs (image; bytes, not decoded)"
    if a[0] != b[0]:
        return f"differs (image: width, height, bit depth, colour type {a[0]} in A, {b[0]} in B)"
    if a[1] != b[1]:
        return "differs (image: palette)"
    if a[2] != b[2]:
        count = sum(1 for x, y in zip(a[2], b[2]) if x != y)
        return f"differs (image: {count} of {len(a[2])} pixel bytes)"
    return "same"


def tolerance_of(relative, tolerances):
    for pattern, tolerance in tolerances:
        if fnmatch.fnmatch(relative, pattern):
            return tolerance
    return 0.0


def compare_file(path_a, path_b, norm_a, norm_b, tolerance=0.0):
    """(result, detail): result is 'same', 'normalised' (same after normalising) or 'differs'."""
    data_a, data_b = read(path_a), read(path_b)
    if data_a == data_b:
        return "same", None
    if data_a.startswith(PNG_SIGNATURE) and data_b.startswith(PNG_SIGNATURE):
        outcome = compare_png(data_a, data_b)
        return ("normalised", "same pixels") if outcome == "same" else ("differs", outcome)
    text_a, text_b = as_text(data_a), as_text(data_b)
    if text_a is None or text_b is None:
        return "differs", f"differs (binary, {len(data_a)} bytes in A, {len(data_b)} in B)"
    detail = compare_text(text_a, text_b, norm_a, norm_b, tolerance)
    return ("normalised", None) if detail is None else ("differs", "differs (text) at " + detail)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", help="the first output tree")
    parser.add_argument("b", help="the second output tree")
    parser.add_argument("--show", type=int, default=20, help="differences printed at most (default 20)")
    parser.add_argument("--tolerance", action="append", default=None, metavar="GLOB=REL",
                        help="relative tolerance of the numbers in text files matching GLOB "
                             "(replaces the default calibration/*.yaml=1e-8; repeatable)")
    args = parser.parse_args(argv[1:])
    try:
        tolerances = DEFAULT_TOLERANCES if args.tolerance is None else [
            (t.rsplit("=", 1)[0], float(t.rsplit("=", 1)[1])) for t in args.tolerance]
    except (ValueError, IndexError):
        print(f"compare_outputs: --tolerance takes GLOB=REL, e.g. 'calibration/*.yaml=1e-8', "
              f"not {args.tolerance}", file=sys.stderr)
        return 2
    for root in (args.a, args.b):
        if not os.path.isdir(root):
            print(f"compare_outputs: {root} is not a folder", file=sys.stderr)
            return 2
    files_a, files_b = list_files(args.a), list_files(args.b)
    only_a = sorted(set(files_a) - set(files_b))
    only_b = sorted(set(files_b) - set(files_a))
    common = sorted(set(files_a) & set(files_b))
    norm_a, norm_b = normaliser(args.a), normaliser(args.b)
    counts = {"same": 0, "normalised": 0, "differs": 0}
    problems = [f"only in A: {p}" for p in only_a] + [f"only in B: {p}" for p in only_b]
    for relative in common:
        result, detail = compare_file(os.path.join(args.a, relative), os.path.join(args.b, relative),
                                      norm_a, norm_b, tolerance_of(relative, tolerances))
        counts[result] += 1
        if result == "differs":
            problems.append(f"{relative}: {detail}")
    for problem in problems[:args.show]:
        print(problem)
    if len(problems) > args.show:
        print(f"... and {len(problems) - args.show} more")
    print(f"compared {len(common)} files: {counts['same']} byte-identical, {counts['normalised']} the same "
          f"after normalising (paths, versions, times, durations, rates, PNG encoding, tolerances), {counts['differs']} "
          f"differ; {len(only_a)} only in A ({args.a}), {len(only_b)} only in B ({args.b})")
    same = not problems
    print("the trees are the same" if same else "the trees differ")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
