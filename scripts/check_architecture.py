#!/usr/bin/env python3
"""Checks docs/ARCHITECTURE.md's layer table against the targets CMake builds.

Usage: check_architecture.py ARCHITECTURE.md TARGETS_TXT

TARGETS_TXT is written by CMake at generate time (cmake/LegtrackHelpers.cmake,
legtrack_write_target_list): one line per library and executable, tab separated:
kind, name (legtrack::<x> for a library), folder, direct link dependencies (space separated).

The table is the first one after the heading "## Layers": columns folder | target | holds, one row
per target, lowest first; an empty folder cell continues the folder above. A target written
"`legtrack::x` (planned)" is not built yet. The rules checked:
  - every target named in the table is built, in the folder of its row (a planned one is not built:
    when it is, the table must say so);
  - every library is in the table, and so is every executable named legtrack-*; any other
    executable (benchmarks) must be in a folder that has a row;
  - a target links only targets listed above it in the table (earlier folders, or earlier rows of
    its own folder); an executable outside the table counts as the last row of its folder.
Exits 0 when all hold, 1 naming every target and link that does not, 2 on unreadable input.
"""

import re
import sys

NAME = re.compile(r"^legtrack(::|-)[A-Za-z0-9_-]+$")


class Row:
    def __init__(self, index, folder, names, planned, line):
        self.index = index
        self.folder = folder
        self.names = names
        self.planned = planned
        self.line = line


def split_cells(line):
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    return cells


def read_table(path):
    """The layer table's rows, in order."""
    with open(path, encoding="utf-8") as f:
        lines = f.read().splitlines()
    start = next((i for i, l in enumerate(lines) if l.startswith("## Layers")), None)
    if start is None:
        raise ValueError(f'{path}: no heading "## Layers"')
    rows = []
    folder = None
    in_table = False
    for number, line in enumerate(lines[start + 1:], start + 2):
        if not line.startswith("|"):
            if in_table:
                break
            if line.startswith("## "):
                break
            continue
        in_table = True
        cells = split_cells(line)
        if len(cells) < 3:
            raise ValueError(f"{path}:{number}: a layer table row needs 3 cells (folder | target | holds)")
        if cells[0] == "folder" or (cells[0] and set(cells[0]) <= set("-: ")):
            continue  # header and separator
        if cells[0]:
            folder = cells[0].strip("`").rstrip("/")
        if folder is None:
            raise ValueError(f"{path}:{number}: the first row of the layer table names no folder")
        names = [n for n in re.findall(r"`([^`]+)`", cells[1]) if NAME.match(n)]
        rows.append(Row(len(rows), folder, names, "planned" in cells[1], number))
    if not rows:
        raise ValueError(f'{path}: no table after "## Layers"')
    return rows


def read_targets(path):
    """{name: (kind, folder, [dependencies])}."""
    targets = {}
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            line = line.rstrip("\n")
            if not line:
                continue
            fields = line.split("\t")
            if len(fields) != 4:
                raise ValueError(f"{path}:{number}: expected 4 tab-separated fields, got {len(fields)}")
            kind, name, folder, deps = fields
            targets[name] = (kind, folder, deps.split())
    return targets


def project_target(dep, targets):
    """The project target a link dependency names, or None for a third-party one."""
    if dep in targets:
        return dep
    if dep.startswith("legtrack_") and "legtrack::" + dep[len("legtrack_"):] in targets:
        return "legtrack::" + dep[len("legtrack_"):]
    return None


def check_names(rows, targets, doc, problems):
    """Every name in the table is built in its row's folder; every library is in the table."""
    position = {}
    for row in rows:
        for name in row.names:
            if name in position:
                problems.append(f"{doc}:{row.line}: {name} is listed twice in the layer table")
            position[name] = (row.index, 0)
            built = targets.get(name)
            if row.planned:
                if built:
                    problems.append(f"{doc}:{row.line}: {name} is built ({built[1]}/) but the layer "
                                    "table calls it planned: describe it and drop '(planned)'")
                continue
            if not built:
                problems.append(f"{doc}:{row.line}: the layer table names {name}, "
                                "but CMake builds no such target")
            elif built[1] != row.folder:
                problems.append(f"{doc}:{row.line}: {name} is built in {built[1]}/, "
                                f"the layer table lists it under {row.folder}/")
    last_row_of = {}
    for row in rows:
        last_row_of[row.folder] = row.index
    for name, (kind, folder, _) in sorted(targets.items()):
        if name in position:
            continue
        if kind == "library" or name.startswith("legtrack-"):
            problems.append(f"{doc}: {kind} {name} ({folder}/) is not in the layer table: add a row "
                            "for it where its links allow")
        elif folder not in last_row_of:
            problems.append(f"{doc}: executable {name} is in {folder}/, a folder the layer table "
                            "has no row for")
        else:
            position[name] = (last_row_of[folder], 1)
    return position


def check_links(rows, targets, position, doc, problems):
    """No target links one listed at or after its own row."""
    links = 0
    for name, (kind, folder, deps) in sorted(targets.items()):
        if name not in position:
            continue
        for dep in deps:
            target = project_target(dep, targets)
            if target is None or target not in position:
                continue
            links += 1
            if position[target] >= position[name]:
                here = rows[position[name][0]]
                there = rows[position[target][0]]
                problems.append(
                    f"{doc}:{here.line}: {name} ({folder}/) links {target} ({targets[target][1]}/), "
                    f"which the layer table lists at or after it (line {there.line}): a target may "
                    "link only targets listed above it; move the row, or the code")
    return links


def main(argv):
    if len(argv) != 3:
        print(__doc__.splitlines()[2], file=sys.stderr)
        return 2
    doc, listing = argv[1], argv[2]
    try:
        rows = read_table(doc)
        targets = read_targets(listing)
    except (OSError, ValueError) as error:
        print(f"check_architecture: {error}", file=sys.stderr)
        return 2
    problems = []
    position = check_names(rows, targets, doc, problems)
    links = check_links(rows, targets, position, doc, problems)
    for problem in problems:
        print(problem, file=sys.stderr)
    if problems:
        print(f"check_architecture: {len(problems)} problem(s) between {doc} and {listing}",
              file=sys.stderr)
        return 1
    print(f"check_architecture: {len(targets)} targets, {links} links between project targets, "
          f"{len(rows)} table rows: the layer table matches")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
