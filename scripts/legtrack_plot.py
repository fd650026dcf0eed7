#!/usr/bin/python3
"""legtrack-plot: draws a line-chart spec (render/chart.h) into a PNG with matplotlib.

Usage: legtrack-plot SPEC.yaml OUT.png [SPEC2.yaml OUT2.png ...]
       legtrack-plot --ranges SPEC.yaml     (prints each panel's x_min x_max y_min y_max, draws nothing)

The spec is the file the stages keep beside each picture (legtrack-convert's <trial>_angles.chart.yaml,
legtrack-evaluate's knees.chart.yaml, ...); its format is documented in render/chart.h and
docs/USER_GUIDE.md ("Chart specs"). One subplot per panel in a grid of `columns`, every panel on the
same x range, one legend for the chart (each series label once, then the shaded ranges' label), grey
shaded ranges behind the data, labelled horizontal lines, NaN breaking a line, and the automatic y
range of render/chart.h (the data, the lines and y_include, at least min_y_span wide, widened to nice
ticks). The picture is `width` pixels wide.

Every spec is read and checked before anything is drawn; each picture is written through a temporary
file in its folder, renamed at the end. Exit 0; 2 for a bad spec or argument (the message names the
file, the line and the field); 3 when Debian's python3-matplotlib or python3-yaml is missing (the stages
then keep the spec and warn). It runs on Debian's interpreter (/usr/bin/python3).
"""

import math
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.transforms as transforms
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    import yaml  # noqa: F401 (checked here; legtrack_io reads with it)
    sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
    import legtrack_io
    from legtrack_io import LineDict
except ImportError as missing:
    print(f"error: legtrack-plot needs Debian's python3-matplotlib and python3-yaml ({missing}). "
          f"Install them: apt-get install python3-matplotlib python3-yaml (or scripts/install-deps.sh)",
          file=sys.stderr)
    sys.exit(3)

FORMAT = "legtrack-line-chart 1"
DPI = 100
MAX_TICKS = 8
MIN_CELL_WIDTH = 100  # pixels per column, as render/chart.h's ValidateLineChart
SHADE = "#d7d7d7"
GRID = "#e1e1e1"
# Pixels around a panel's plot area inside its grid cell, and above the grid.
CELL_LEFT, CELL_RIGHT, CELL_TOP, CELL_BOTTOM = 78, 28, 26, 58
TITLE_HEIGHT, LEGEND_ROW = 36, 24


class SpecError(Exception):
    """A bad spec or argument: the message names the file, the line and the field."""


def load_yaml(path):
    try:
        return legtrack_io.load(path)
    except legtrack_io.YamlReadError as error:
        raise SpecError(str(error)) from None


# ---------------------------------------------------------------------------------------------------
# Reading and checking a spec

class Fields:
    """One mapping of the spec: typed reads that name the file, line and field path in every error."""

    def __init__(self, path, node, field):
        self.path, self.node, self.field = path, node, field
        self.read = set()

    def where(self, key=None):
        line = self.node.line_of(key) if key is not None else self.node.line
        name = f"{self.field}.{key}" if self.field and key is not None else (key or self.field or "the chart")
        return f"{self.path}:{line}: field '{name}'"

    def fail(self, key, problem, hint=""):
        raise SpecError(f"{self.where(key)}: {problem}" + (f". {hint}" if hint else ""))

    def get(self, key, default=None, required=False):
        self.read.add(key)
        if key not in self.node:
            if required:
                self.fail(key, "is missing")
            return default
        return self.node[key]

    def text(self, key):
        value = self.get(key, "")
        if not isinstance(value, str):
            self.fail(key, f"{value!r}: expected text")
        return value

    def integer(self, key, default, minimum):
        value = self.get(key, default)
        if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
            self.fail(key, f"{value!r}: expected an integer >= {minimum}")
        return value

    def boolean(self, key, default):
        value = self.get(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"{value!r}: expected true or false")
        return value

    def number(self, key, default=math.nan):
        value = self.get(key, default)
        number = as_number(value)
        if number is None:
            self.fail(key, f"{value!r}: expected a number (.nan for none)")
        return number

    def numbers(self, key, value=None, size=None):
        value = self.get(key, []) if value is None else value
        if not isinstance(value, list):
            self.fail(key, f"{value!r}: expected a list of numbers like [1, 2, .nan]")
        out = [as_number(v) for v in value]
        for v, n in zip(value, out):
            if n is None:
                self.fail(key, f"{v!r} in the list is not a number")
        if size is not None and len(out) != size:
            self.fail(key, f"{len(out)} values, expected {size}")
        return out

    def colour(self, key, default):
        value = self.get(key, default)
        if not (isinstance(value, str) and len(value) == 7 and value[0] == "#"
                and all(c in "0123456789abcdefABCDEF" for c in value[1:])):
            self.fail(key, f"{value!r} is not a colour", 'Write colours as "#rrggbb" (quoted)')
        return value

    def maps(self, key):
        value = self.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, LineDict) for v in value):
            self.fail(key, "expected a list of mappings ('- key: value' items)")
        return [Fields(self.path, v, f"{self.name(key)}[{i}]") for i, v in enumerate(value)]

    def name(self, key):
        return f"{self.field}.{key}" if self.field else key

    def finish(self):
        for key in self.node:
            if key not in self.read:
                self.fail(key, "unknown field", "Known fields here: " + ", ".join(sorted(self.read)))


def as_number(value):
    """A number of the spec (YAML reads 1e-05 as text: it is a number too), or None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None


def check_range(fields, lo, hi, lo_key, hi_key):
    if math.isnan(lo) != math.isnan(hi):
        fields.fail(lo_key if math.isnan(hi) else hi_key, f"only one of {lo_key} and {hi_key} is given",
                    "Give both (a fixed range) or neither (from the data)")
    if not math.isnan(lo) and not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        fields.fail(lo_key, f"{lo_key} = {lo}, {hi_key} = {hi}: expected finite values with {lo_key} < {hi_key}")


def read_line(f, dashed, thickness, colour):
    return {"label": f.text("label"), "colour": f.colour("colour", colour), "dashed": f.boolean("dashed", dashed),
            "thickness": f.integer("thickness", thickness, 1)}


def read_panel(f):
    panel = {"title": f.text("title"), "y_label": f.text("y_label"), "y_min": f.number("y_min"),
             "y_max": f.number("y_max"), "y_include": f.numbers("y_include"),
             "min_y_span": f.number("min_y_span", 0.0)}
    check_range(f, panel["y_min"], panel["y_max"], "y_min", "y_max")
    if not (math.isfinite(panel["min_y_span"]) and panel["min_y_span"] >= 0):
        f.fail("min_y_span", f"{panel['min_y_span']}: expected a number >= 0")
    if not all(math.isfinite(v) for v in panel["y_include"]):
        f.fail("y_include", "a value is not finite")
    shaded = f.get("shaded", [])
    if not isinstance(shaded, list):
        f.fail("shaded", f"{shaded!r}: expected a list of [x_begin, x_end] pairs")
    panel["shaded"] = [f.numbers("shaded", pair, 2) for pair in shaded]
    for begin, end in panel["shaded"]:
        if not (math.isfinite(begin) and math.isfinite(end) and begin <= end):
            f.fail("shaded", f"[{begin}, {end}]: expected finite x_begin <= x_end")
    panel["lines"] = []
    for h in f.maps("horizontal_lines"):
        line = read_line(h, True, 1, "#5a5a5a")
        line["y"] = h.number("y", None)
        if not math.isfinite(line["y"]):
            h.fail("y", "is missing or not finite")
        h.finish()
        panel["lines"].append(line)
    panel["series"] = []
    for s in f.maps("series"):
        series = read_line(s, False, 2, "#1f77b4")
        series["x"] = s.numbers("x")
        series["y"] = s.numbers("y")
        if len(series["x"]) != len(series["y"]):
            s.fail("y", f"x has {len(series['x'])} values and y {len(series['y'])}",
                   "Give x and y of the same length (.nan for a missing value)")
        s.finish()
        panel["series"].append(series)
    f.finish()
    return panel


def read_spec(path):
    """The chart of a spec file, checked; SpecError naming the file, line and field."""
    doc = load_yaml(path)
    if not isinstance(doc, LineDict):
        raise SpecError(f"{path}: not a chart spec (expected a mapping with 'format: {FORMAT}')")
    f = Fields(path, doc, "")
    fmt = f.get("format", required=True)
    if fmt != FORMAT:
        f.fail("format", f"{fmt!r} is not a chart spec of this program", f"Expected 'format: {FORMAT}'")
    chart = {"title": f.text("title"), "x_label": f.text("x_label"), "shaded_label": f.text("shaded_label"),
             "columns": f.integer("columns", 1, 1), "width": f.integer("width", 1200, 200),
             "panel_height": f.integer("panel_height", 300, 100), "x_min": f.number("x_min"),
             "x_max": f.number("x_max")}
    if chart["width"] // chart["columns"] < MIN_CELL_WIDTH:
        f.fail("columns", f"{chart['columns']} columns in {chart['width']} px leave each panel too small to draw",
               "Increase the width, or use fewer columns")
    check_range(f, chart["x_min"], chart["x_max"], "x_min", "x_max")
    chart["panels"] = [read_panel(p) for p in f.maps("panels")]
    if not chart["panels"]:
        f.fail("panels", "no panel", "Give at least one panel")
    f.finish()
    return chart


# ---------------------------------------------------------------------------------------------------
# Ranges (render/chart.h)

def widen_degenerate(lo, hi):
    if lo > hi:
        return 0.0, 1.0
    if hi - lo <= 1e-12 * max(1.0, abs(lo)):
        half = 1.0 if lo == 0.0 else 0.1 * abs(lo)
        return lo - half, hi + half
    return lo, hi


def nice_step(lo, hi):
    """The smallest step of 1, 2 or 5 x 10^k giving at most MAX_TICKS multiples in [lo, hi]."""
    decade = 10.0 ** (math.floor(math.log10((hi - lo) / MAX_TICKS)) - 1)
    while True:
        for m in (1.0, 2.0, 5.0):
            step = m * decade
            if math.floor(hi / step + 1e-9) - math.ceil(lo / step - 1e-9) + 1 <= MAX_TICKS:
                return step
        decade *= 10


def finite_points(series):
    return [(x, y) for x, y in zip(series["x"], series["y"]) if math.isfinite(x) and math.isfinite(y)]


def x_range(chart):
    if not math.isnan(chart["x_min"]):
        return chart["x_min"], chart["x_max"]
    lo, hi = math.inf, -math.inf
    for panel in chart["panels"]:
        for s in panel["series"]:
            for x, _ in finite_points(s):
                lo, hi = min(lo, x), max(hi, x)
        for begin, end in panel["shaded"]:
            lo, hi = min(lo, begin), max(hi, end)
    return widen_degenerate(lo, hi)


def y_range(panel):
    """(lo, hi, step): the fixed range (step None) or the automatic one on nice ticks."""
    if not math.isnan(panel["y_min"]):
        return panel["y_min"], panel["y_max"], None
    values = [y for s in panel["series"] for _, y in finite_points(s)]
    values += [h["y"] for h in panel["lines"]] + panel["y_include"]
    lo, hi = (min(values), max(values)) if values else (math.inf, -math.inf)
    if lo <= hi and hi - lo < panel["min_y_span"]:
        middle = 0.5 * (lo + hi)
        lo, hi = middle - 0.5 * panel["min_y_span"], middle + 0.5 * panel["min_y_span"]
    lo, hi = widen_degenerate(lo, hi)
    lines_clear = False
    for _ in range(6):  # widening can add ticks: settle in a few rounds
        step = nice_step(lo, hi)
        wide_lo, wide_hi = math.floor(lo / step + 1e-9) * step, math.ceil(hi / step - 1e-9) * step
        if not lines_clear and wide_lo == lo and wide_hi == hi:
            lines_clear = True  # a horizontal line on the frame would hide in it: one more tick that side
            for h in panel["lines"]:
                if abs(h["y"] - wide_hi) < 1e-9 * step:
                    wide_hi += step
                if abs(h["y"] - wide_lo) < 1e-9 * step and h["y"] not in panel["y_include"]:
                    wide_lo -= step
        if wide_lo == lo and wide_hi == hi:
            break
        lo, hi = wide_lo, wide_hi
    return lo, hi, nice_step(lo, hi)


# ---------------------------------------------------------------------------------------------------
# Drawing

def points(pixels):
    return pixels * 72.0 / DPI


def legend_entries(chart):
    handles, labels = [], []
    for panel in chart["panels"]:
        for s in panel["series"]:
            if s["label"] and s["label"] not in labels:
                labels.append(s["label"])
                handles.append(Line2D([], [], color=s["colour"], linestyle="--" if s["dashed"] else "-",
                                      linewidth=points(s["thickness"])))
    if chart["shaded_label"] and any(panel["shaded"] for panel in chart["panels"]):
        labels.append(chart["shaded_label"])
        handles.append(Patch(facecolor=SHADE, edgecolor="none"))
    return handles, labels


def draw_series(ax, s):
    style = {"color": s["colour"], "linewidth": points(s["thickness"]), "linestyle": "--" if s["dashed"] else "-"}
    x = [v if math.isfinite(v) else math.nan for v in s["x"]]
    y = [v if math.isfinite(v) else math.nan for v in s["y"]]
    ax.plot(x, y, **style)  # NaN breaks the line
    ok = [math.isfinite(a) and math.isfinite(b) for a, b in zip(x, y)]
    lone = [i for i in range(len(ok)) if ok[i] and not (i > 0 and ok[i - 1]) and not (i + 1 < len(ok) and ok[i + 1])]
    if lone:  # a value between gaps: a dot, not nothing
        ax.plot([x[i] for i in lone], [y[i] for i in lone], linestyle="none", marker="o", color=s["colour"],
                markersize=points(2 * s["thickness"] + 1))


def draw_panel(ax, chart, panel, xs, x_label):
    ax.set_axisbelow(True)
    ax.grid(True, color=GRID, linewidth=0.8)
    for begin, end in panel["shaded"]:
        ax.axvspan(begin, end, facecolor=SHADE, edgecolor="none", zorder=0)
    label_at = transforms.blended_transform_factory(ax.transAxes, ax.transData)
    for h in panel["lines"]:
        ax.axhline(h["y"], color=h["colour"], linestyle="--" if h["dashed"] else "-", linewidth=points(h["thickness"]))
        if h["label"]:
            ax.text(0.99, h["y"], h["label"], transform=label_at, ha="right", va="bottom", color=h["colour"],
                    fontsize=9)
    for s in panel["series"]:
        draw_series(ax, s)
    ax.set_xlim(*xs)
    lo, hi, step = y_range(panel)
    ax.set_ylim(lo, hi)
    if step is not None:
        ax.set_yticks([k * step for k in range(round(lo / step), round(hi / step) + 1)])
    ax.set_title(panel["title"], loc="left", fontsize=11)
    ax.set_ylabel(panel["y_label"])
    if x_label:
        ax.set_xlabel(chart["x_label"])


def draw(chart, out):
    columns, width, cell_height = chart["columns"], chart["width"], chart["panel_height"]
    rows = (len(chart["panels"]) + columns - 1) // columns
    handles, labels = legend_entries(chart)
    per_row = max(1, width // 190)
    header = (TITLE_HEIGHT if chart["title"] else 6) + LEGEND_ROW * ((len(labels) + per_row - 1) // per_row)
    height = header + rows * cell_height + 4
    fig = plt.figure(figsize=(width / DPI, height / DPI), dpi=DPI)
    cell_width = width / columns
    grid = fig.add_gridspec(
        rows, columns, left=CELL_LEFT / width, right=1 - CELL_RIGHT / width, top=1 - (header + CELL_TOP) / height,
        bottom=(4 + CELL_BOTTOM) / height, wspace=(CELL_LEFT + CELL_RIGHT) / (cell_width - CELL_LEFT - CELL_RIGHT),
        hspace=(CELL_TOP + CELL_BOTTOM) / (cell_height - CELL_TOP - CELL_BOTTOM))
    xs = x_range(chart)
    count = len(chart["panels"])
    for i, panel in enumerate(chart["panels"]):
        ax = fig.add_subplot(grid[i // columns, i % columns])
        draw_panel(ax, chart, panel, xs, i + columns >= count)  # x label where no panel is below
    if chart["title"]:
        fig.suptitle(chart["title"], y=1 - 8 / height, va="top", fontsize=14, fontweight="bold")
    if labels:
        fig.legend(handles, labels, loc="upper center", ncol=min(per_row, len(labels)), frameon=False,
                   bbox_to_anchor=(0.5, 1 - ((TITLE_HEIGHT if chart["title"] else 6) - 4) / height))
    save(fig, out)
    plt.close(fig)


def save(fig, out):
    try:
        legtrack_io.write_atomically(out, lambda f: fig.savefig(f, format="png", dpi=DPI), binary=True)
    except legtrack_io.WriteError as error:
        raise SpecError(str(error)) from None


def check_output(path):
    if os.path.isdir(path):
        raise SpecError(f"{path}: is a folder, where the picture is to be written")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise SpecError(f"{path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise SpecError(f"{path}: cannot be written: {folder} is not writable (read-only?)")


def main(argv):
    args = argv[1:]
    if not args or len(args) % 2 or args[0] in ("-h", "--help"):
        print(__doc__ if args[:1] in (["-h"], ["--help"]) else
              "error: expected SPEC.yaml OUT.png pairs (legtrack-plot --help)", file=sys.stderr)
        return 0 if args[:1] in (["-h"], ["--help"]) else 2
    if args[0] == "--ranges":
        try:
            chart = read_spec(args[1])
        except SpecError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        xs = x_range(chart)
        for panel in chart["panels"]:
            print(" ".join(repr(v) for v in (*xs, *y_range(panel)[:2])))
        return 0
    pairs = list(zip(args[0::2], args[1::2]))
    try:
        charts = [read_spec(spec) for spec, _ in pairs]  # every spec checked before anything is drawn
        for _, out in pairs:
            check_output(out)
        for chart, (_, out) in zip(charts, pairs):
            draw(chart, out)
    except SpecError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
