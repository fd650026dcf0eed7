#!/usr/bin/env python3
"""Tests of legtrack-report (scripts/legtrack_report.py) on run folders the test makes itself.

Usage: report_test.py CASE BIN_DIR WORK_DIR
  page             a short tracked run (the built tools on a tiny simulated session, stamped as
                   legtrack-run stamps its stages), its page opened in headless Chromium: every picture
                   loads, every section is there, the error table holds evaluation.yaml's numbers
  not_a_run        a folder without run.yaml, a missing folder: exit 2 naming it, nothing written
  broken_stamps    malformed stage.yaml and run.yaml: exit 2 naming the file, line and field; an earlier
                   page is left as it was
  missing_stages   failed, not-run and unfinished stages, an unreadable tool output, a tool without a
                   section: the page is written and each section says what is missing
Exits 0 when the case holds, 1 naming what does not.
"""

import hashlib
import html.parser
import os
import shutil
import subprocess
import sys
import time

BIN = ""
FRAMES = 6
OVERLAY_EVERY = 2


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def report(*args):
    """Runs legtrack-report; (exit code, stdout + stderr)."""
    result = subprocess.run([os.path.join(BIN, "legtrack-report"), *args], capture_output=True, text=True)
    return result.returncode, result.stdout + result.stderr


# ---------------------------------------------------------------------------------------------------
# A run folder as legtrack-run writes it

class RunFolder:
    def __init__(self, root, name="report_test"):
        self.root = root
        self.name = name
        self.entries = []
        os.makedirs(root, exist_ok=True)

    def stamp(self, stage, tool, command, seconds=0.5, options=None):
        """stage.yaml of a stage that succeeded (the runner's contract)."""
        folder = os.path.join(self.root, stage)
        quoted = ", ".join(f'"{a}"' for a in command)
        digest = hashlib.sha256(" ".join(command).encode()).hexdigest()
        write(os.path.join(folder, "stage.yaml"),
              f"legtrack_stage: 1\nstage: {stage}\ntool: {tool}\ncommand: [{quoted}]\n"
              f'version: "legtrack test"\nhash: {digest}\noptions: {options or "{}"}\ninputs: []\n'
              f"started: 2026-12-25T09:12:00Z\nseconds: {seconds}\n")

    def entry(self, stage, tool, status, seconds=0.5, reason="no earlier run"):
        self.entries.append(f'  - {{stage: {stage}, tool: {tool}, status: {status}, seconds: {seconds}, '
                            f'reason: "{reason}"}}\n')

    def run_tool(self, stage, tool, args, log=None):
        """Runs legtrack-<first word of tool> [subcommand] args; its output into <stage>/log.txt; stamps it."""
        words = tool.split()
        command = [os.path.join(BIN, "legtrack-" + words[0]), *words[1:], *args]
        start = time.monotonic()
        result = subprocess.run(command, capture_output=True, text=True)
        seconds = round(time.monotonic() - start, 2)
        check(result.returncode == 0, f"{' '.join(command)} exited {result.returncode}:\n{result.stderr}")
        write(os.path.join(self.root, stage, "log.txt"), result.stdout + result.stderr)
        self.stamp(stage, tool, command, seconds)
        self.entry(stage, tool, "ran", seconds)

    def finish(self):
        write(os.path.join(self.root, "run.yaml"),
              f"legtrack_run: 1\nname: {self.name}\npipeline: /nowhere/{self.name}.yaml\n"
              f"started: 2026-12-25T09:10:11Z\nseconds: 12.5\nstages:\n{''.join(self.entries)}")


def tracked_run(root):
    """simulate -> calibrate (+ compare) -> prior build / info -> fit -> track x2 -> evaluate."""
    run = RunFolder(root)
    p = lambda *parts: os.path.join(root, *parts)
    write(p("..", "scenario.yaml"),
          f"preset: small\nframes: {FRAMES}\ncalibration: {{num_views: 12}}\n"
          "outputs: {truth_buffers: false, markers: false, scan: false}\n")
    run.run_tool("session", "simulate", ["--scenario", p("..", "scenario.yaml"), "--threads", "2", "--quiet",
                                         "--out", p("session")])
    rig = p("session", "rig.yaml")
    os.makedirs(p("calibration"))
    run.run_tool("calibration", "calibrate", ["--target", p("session", "calibration", "cube.yaml"), "--images",
                                              p("session", "calibration"), "--out", p("calibration", "rig.yaml")])
    os.makedirs(p("calibration.check"))
    run.run_tool("calibration.check", "calibrate compare",
                 [rig, p("calibration", "rig.yaml"), "--out", p("calibration.check", "compare.yaml")])
    os.makedirs(p("prior"))
    run.run_tool("prior", "prior build", ["--out", p("prior", "prior.yaml"), p("session", "truth", "angles.csv")])
    os.makedirs(p("prior.info"))
    run.run_tool("prior.info", "prior info", [p("prior", "prior.yaml")])
    model = p("session", "truth", "subject.yaml")
    run.run_tool("fit", "fit", ["--session", p("session"), "--rig", rig, "--model", model, "--posture", "walking",
                                "--headings", "4", "--refine-candidates", "2", "--threads", "2", "--out", p("fit")])
    common = ["--session", p("session"), "--rig", rig, "--model", model, "--init", p("fit", "pose.yaml"),
              "--overlay-every", str(OVERLAY_EVERY), "--overlay-video", "false", "--threads", "2", "--quiet"]
    run.run_tool("track.prior", "track", common + ["--prior", p("prior", "prior.yaml"), "--out", p("track.prior")])
    run.run_tool("track.no_prior", "track", common + ["--no-prior", "--out", p("track.no_prior")])
    run.run_tool("evaluation", "evaluate", ["--tracked", "prior=" + p("track.prior"), "--tracked",
                                            "no_prior=" + p("track.no_prior"), "--reference",
                                            p("session", "truth", "angles.csv"), "--out", p("evaluation")])
    run.finish()
    return run


# ---------------------------------------------------------------------------------------------------
# Reading the page

class Page(html.parser.HTMLParser):
    """The elements a test looks at: pictures, sections, the image check, table cells with their text."""

    def __init__(self, text):
        super().__init__()
        self.images = 0
        self.sections = []
        self.by_id = {}
        self.cells = []   # [attributes, text] of every <td>
        self.headings = []
        self._cell = None
        self._heading = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.by_id[attrs["id"]] = attrs
        if tag == "img":
            self.images += 1
        elif tag == "section":
            self.sections.append(attrs.get("id"))
        elif tag == "td":
            self._cell = [attrs, ""]
            self.cells.append(self._cell)
        elif tag in ("h2", "h3"):
            self._heading = [tag, ""]
            self.headings.append(self._heading)

    def handle_endtag(self, tag):
        if tag == "td":
            self._cell = None
        elif tag in ("h2", "h3"):
            self._heading = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data
        if self._heading is not None:
            self._heading[1] += data


def find_chromium():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    check(chromium, "chromium is not installed: run scripts/install-deps.sh (it installs Debian's chromium)")
    return chromium


def chromium_dom(chromium, page_path, work):
    profile = os.path.join(work, "chromium-profile")
    result = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                             f"--user-data-dir={profile}", "--virtual-time-budget=10000", "--dump-dom",
                             "file://" + os.path.abspath(page_path)],
                            capture_output=True, text=True, timeout=180)
    check(result.returncode == 0 and "<html" in result.stdout,
          f"chromium exited {result.returncode} without the page:\n{result.stderr[-3000:]}")
    return result.stdout


def section_text(text, anchor):
    start = text.find(f'<section id="{anchor}">')
    check(start >= 0, f"the page has no section '{anchor}'")
    return text[start:text.find("</section>", start)]


# ---------------------------------------------------------------------------------------------------
# Cases

def case_page(work):
    import yaml
    chromium = find_chromium()
    root = os.path.join(work, "run")
    tracked_run(root)
    code, output = report(root)
    page_path = os.path.join(root, "report", "index.html")
    check(code == 0, f"legtrack-report exited {code}: {output}")
    check(f"wrote {page_path}" in output, f"it does not say where the page is: {output}")
    text = read(page_path)
    check("src=\"http" not in text and "src=\"file" not in text and "<link" not in text,
          "the page loads something from elsewhere")
    page = Page(text)

    # Every section, in order.
    check(page.sections == ["run", "calibration", "prior", "fit", "angles", "errors", "overlays"],
          f"sections: {page.sections}")
    # The pictures: 4 coverage, 4 fit overlays, the curves, and 3 frames per camera of each track stage.
    overlay_frames = min(3, len(range(0, FRAMES, OVERLAY_EVERY)))
    expected = 4 + 4 + 1 + 2 * 4 * overlay_frames
    check(page.images == expected, f"{page.images} pictures on the page, expected {expected}")
    check(sorted(os.listdir(os.path.join(root, "report"))) == ["index.html"],
          f"report/ holds {os.listdir(os.path.join(root, 'report'))}: a temporary file was left")

    # Chromium loads every picture.
    dom = Page(chromium_dom(chromium, page_path, work))
    verdict = dom.by_id.get("image-check", {})
    check(verdict.get("data-total") == str(expected) and verdict.get("data-loaded") == str(expected),
          f"chromium: {verdict.get('data-loaded')} of {verdict.get('data-total')} pictures loaded, "
          f"expected {expected}; failed: {verdict.get('data-failed')}")
    check(verdict.get("data-failed") == "", f"pictures that did not load: {verdict.get('data-failed')}")

    # The run table: every stage with its tool and status.
    run_cells = [c[1] for c in page.cells]
    for stage in ("session", "calibration", "calibration.check", "prior", "prior.info", "fit", "track.prior",
                  "track.no_prior", "evaluation"):
        check(stage in run_cells, f"the run table lacks stage {stage}")
    check(run_cells.count("ran") == 9, f"{run_cells.count('ran')} stages shown as ran, expected 9")

    # The calibration: one row per camera, with the comparison against the true rig.
    calibration = section_text(text, "calibration")
    check(calibration.count("<tr><td>cam") == 4 and "centre error (mm)" in calibration,
          "the calibration table lacks cameras or the comparison")
    # The prior: N and the dimensions from both prior.yaml and prior info's log.
    prior = Page(section_text(text, "prior")).cells
    rows = [[c[1] for c in prior[i:i + 7]] for i in range(0, len(prior), 7)]
    check([r[2:4] for r in rows] == [[str(FRAMES), "12"], [str(FRAMES), "12"]], f"prior rows: {rows}")
    check(rows[0][4] == rows[1][4], f"sigma differs between prior.yaml and prior info: {rows}")
    # The fit: per camera IoU and confidence, the chosen candidate.
    fit = section_text(text, "fit")
    check(fit.count("<tr><td>cam") == 4 and "Chosen of 32 candidates" in fit, "the fit residuals are incomplete")

    # The error table holds evaluation.yaml's numbers.
    with open(os.path.join(root, "evaluation", "evaluation.yaml"), encoding="utf-8") as f:
        evaluation = yaml.safe_load(f)
    shown = {(c[0]["data-run"], c[0]["data-quantity"]): c for c in page.cells if "data-run" in c[0]}
    compared = 0
    for run in evaluation["runs"]:
        truth = {j: v["rmse"] for j, v in run["joints_deg"].items()}
        truth["mean"] = run["mean_rmse_deg"]
        truth["pelvis_mm"] = run["pelvis_distance_m"]["rmse"] * 1000.0
        truth["pelvis_deg"] = run["pelvis_orientation_deg"]["rmse"]
        for quantity, value in truth.items():
            attrs, shown_text = shown.get((run["label"], quantity), ({}, None))
            check("data-value" in attrs, f"the error table lacks {run['label']} {quantity}")
            check(float(attrs["data-value"]) == value,
                  f"{run['label']} {quantity}: the page says {attrs['data-value']}, evaluation.yaml {value}")
            digits = 1 if quantity == "pelvis_mm" else 2
            check(shown_text == f"{value:.{digits}f}", f"{run['label']} {quantity} shown as {shown_text}")
            compared += 1
    check(compared == 2 * 15, f"{compared} error cells compared, expected 30")
    print(f"page: {expected} pictures loaded in chromium, {compared} error cells equal evaluation.yaml's")


def case_not_a_run(work):
    empty = os.path.join(work, "empty")
    os.makedirs(empty)
    code, output = report(empty)
    check(code == 2, f"exit {code} for a folder without run.yaml: {output}")
    check(f"error: {empty}: not a run folder: it has no run.yaml" in output, f"message: {output}")
    check(os.listdir(empty) == [], f"it wrote into the folder: {os.listdir(empty)}")
    missing = os.path.join(work, "missing")
    code, output = report(missing)
    check(code == 2 and f"{missing}: no such folder" in output, f"exit {code}, message: {output}")
    check(not os.path.exists(missing), "it made the missing folder")
    print("not_a_run: refused, named, nothing written")


def minimal_run(root):
    run = RunFolder(root)
    run.stamp("prior", "prior build", ["/bin/legtrack-prior", "build", "--out", os.path.join(root, "prior", "p.yaml")])
    write(os.path.join(root, "prior", "p.yaml"), "joint_names: [a, b]\nsigma: 0.1\nsigma_rule: silverman\n"
          "num_samples: 40\n")
    run.entry("prior", "prior build", "ran")
    run.finish()
    return run


def expect_refused(root, where, words, page_before):
    code, output = report(root)
    check(code == 2, f"exit {code}, expected 2, for {where}: {output}")
    check(f"error: {where}" in output, f"the message does not name {where}: {output}")
    for word in words:
        check(word in output, f"the message lacks '{word}': {output}")
    check(read(os.path.join(root, "report", "index.html")) == page_before, "the earlier page changed")
    check(os.listdir(os.path.join(root, "report")) == ["index.html"], "a temporary file was left")


def case_broken_stamps(work):
    root = os.path.join(work, "run")
    minimal_run(root)
    code, output = report(root)
    check(code == 0, f"the good run: exit {code}: {output}")
    before = read(os.path.join(root, "report", "index.html"))
    stamp = os.path.join(root, "prior", "stage.yaml")
    good = read(stamp)

    write(stamp, good.replace("command: [", "command: [[", 1))  # an unclosed flow sequence
    expect_refused(root, stamp + ":", ["not valid YAML", "--only prior --force"], before)
    write(stamp, good.replace("legtrack_stage: 1", "legtrack_stage: 2"))
    expect_refused(root, stamp + ":1", ["legtrack_stage = 2", "expected 1"], before)
    write(stamp, good.replace("stage: prior\n", "stage: fit\n"))
    expect_refused(root, stamp + ":2", ["stage = 'fit'", "expected 'prior'"], before)
    write(stamp, good.replace("tool: prior build", "tool: [prior]"))
    expect_refused(root, stamp + ":3", ["tool = ['prior']"], before)
    write(stamp, good.replace("seconds: 0.5", "seconds: soon"))
    expect_refused(root, stamp + ":10", ["seconds = 'soon'", "expected a number"], before)
    write(stamp, good.replace("inputs: []", "inputs: [--session]"))
    expect_refused(root, stamp + ":8", ["inputs = ['--session']", "expected a list of {name, path, sha256}"], before)
    write(stamp, "- just\n- a list\n")
    expect_refused(root, stamp + ":1", ["not a stage stamp"], before)
    write(stamp, good)

    run_yaml = os.path.join(root, "run.yaml")
    good_run = read(run_yaml)
    write(run_yaml, good_run.replace("status: ran", "status: done"))
    expect_refused(root, run_yaml + ":7", ["status = 'done'", "ran, skipped, failed, not_run"], before)
    write(run_yaml, good_run.replace("legtrack_run: 1", "legtrack_run: one"))
    expect_refused(root, run_yaml + ":1", ["legtrack_run = 'one'"], before)
    write(run_yaml, good_run.replace("stages:\n", "stages: 3\nsteps:\n"))
    expect_refused(root, run_yaml + ":6", ["stages = 3", "expected a list"], before)
    write(run_yaml, good_run + "  - {stage: prior, tool: fit, status: ran}\n")
    expect_refused(root, run_yaml + ":8", ["stage = 'prior'", "stages[1]: listed twice"], before)
    write(run_yaml, good_run + "  - {stage: x, tool: fit, status: ran\n")
    expect_refused(root, run_yaml + ":", ["not valid YAML"], before)
    write(run_yaml, good_run)
    code, output = report(root)
    check(code == 0, f"the repaired run: exit {code}: {output}")
    print("broken_stamps: every malformed file refused with its line and field, the earlier page kept")


def case_missing_stages(work):
    root = os.path.join(work, "run")
    run = RunFolder(root, "partial")
    run.stamp("session", "simulate", ["/bin/legtrack-simulate", "--out", os.path.join(root, "session")])
    run.entry("session", "simulate", "ran", 3.0)
    os.makedirs(os.path.join(root, "calibration"))          # ran, but no stamp: it did not finish
    run.entry("calibration", "calibrate", "ran", 1.0)
    run.stamp("fit", "fit", ["/bin/legtrack-fit", "--out", os.path.join(root, "fit")])
    write(os.path.join(root, "fit", "fit.yaml"), "cameras: {cam1: [unclosed\n")  # unreadable output
    run.entry("fit", "fit", "skipped", 0, "inputs and options unchanged")
    write(os.path.join(root, "track", "log.txt"), "error: something\n")
    run.entry("track", "track", "failed", 2.0, "options changed")
    run.entry("evaluation", "evaluate", "not_run", 0, "an earlier stage failed")
    # An evaluation kept from an earlier run whose tracked angles are gone, one run lost.
    run.stamp("evaluation.old", "evaluate", ["/bin/legtrack-evaluate", "--out", os.path.join(root, "evaluation.old")])
    write(os.path.join(root, "evaluation.old", "evaluation.yaml"),
          "options: {loss_threshold: 15}\nreference: {path: /gone/angles.csv, format: angles.csv}\nruns:\n"
          "  - label: a\n    source: /gone/track/angles.csv\n    mean_rmse_deg: 21.5\n"
          "    joints_deg: {knee_angle_r: {rmse: 30.25}, knee_angle_l: {rmse: 12.75}}\n"
          "    loss_of_track: {lost: true, first_frame: 3, first_time: 0.05, frames_over: 4, ranges: \"3-6\"}\n")
    run.entry("evaluation.old", "evaluate", "skipped", 0, "inputs and options unchanged")
    run.finish()
    out = os.path.join(work, "elsewhere", "page.html")
    code, output = report(root, "--out", out)
    check(code == 0, f"exit {code}: {output}")
    check(f"wrote {out}" in output, f"it does not say where the page is: {output}")
    text = read(out)
    page = Page(text)
    check(page.sections == ["run", "calibration", "prior", "fit", "angles", "errors", "overlays"],
          f"sections: {page.sections}")
    expectations = {
        "calibration": "stage calibration (calibrate) has no stage.yaml: it did not finish",
        "prior": "This run has no &#x27;prior build&#x27; or &#x27;prior info&#x27; or &#x27;convert&#x27; stage",
        "fit": "stage fit: " + os.path.join(root, "fit", "fit.yaml") + " cannot be read",
        "overlays": "stage track (track) failed: see track/log.txt",
        "angles": "stage evaluation (evaluate) did not run",
        "errors": "stage evaluation (evaluate) did not run",
    }
    angles, errors = section_text(text, "angles"), section_text(text, "errors")
    check("Not drawn (no tracked angles.csv or errors file to read): a" in angles, "the curves do not say why")
    check("lost from frame 3 (0.050 s); 4 frames over: 3-6" in errors, "the loss of track is not in the table")
    cells = {c[0].get("data-quantity"): c[1] for c in Page(errors).cells if "data-run" in c[0]}
    check(cells.get("knee_angle_r") == "30.25" and cells.get("mean") == "21.50", f"error cells: {cells}")
    for anchor, words in expectations.items():
        check(words in section_text(text, anchor), f"section {anchor} does not say '{words}'")
    # simulate has no section: it is in the run table only.
    check("simulate" in section_text(text, "run") and text.count(">session<") == 1,
          "the simulate stage is not (only) in the run table")
    statuses = [c[1] for c in page.cells if "status" in c[0].get("class", "")]
    check(statuses == ["ran", "ran", "skipped", "failed", "not_run", "skipped"], f"statuses: {statuses}")
    check(page.images == 0, f"{page.images} pictures on a page with nothing to show")
    print("missing_stages: every section says what is missing")


CASES = {"page": case_page, "not_a_run": case_not_a_run, "broken_stamps": case_broken_stamps,
         "missing_stages": case_missing_stages}


def main(argv):
    global BIN
    if len(argv) != 4 or argv[1] not in CASES:
        print(__doc__.splitlines()[2], file=sys.stderr)
        return 2
    BIN = argv[2]
    work = argv[3]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    try:
        CASES[argv[1]](work)
    except Failure as failure:
        print(f"FAILED {argv[1]}: {failure}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
