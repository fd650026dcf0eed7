#!/usr/bin/python3
"""legtrack-report: one self-contained HTML page for a pipeline run (legtrack-run's run folder).

Usage: legtrack-report RUN_DIR [--out FILE]      (default FILE: RUN_DIR/report/index.html)

Reads the run folder the runner writes (docs/USER_GUIDE.md, "The run report"):
  RUN_DIR/run.yaml             the runner's summary: the run's name and one entry per stage (its
                               tool, status ran | skipped | failed | not_run, seconds, reason)
  RUN_DIR/<stage>/stage.yaml   the stage's stamp (tool, command, inputs, ...), written when it succeeded
  RUN_DIR/<stage>/...          the tool's outputs (a tool whose --out is a file: that file is in here)
Sections are found by each stamp's `tool`, never by the folder's name: the run table (every stage),
the calibration (`calibrate`, with `calibrate compare` against the true rig), the priors (`prior
build`, `prior info`, `convert`), the first-pose fit (`fit`), the joint angles against the reference
and the error tables (`evaluate`, with the tracked runs' angles.csv), and overlay thumbnails (`track`).
A tool without a section is in the run table only; a section whose stage failed, did not run or left
an unreadable file says so instead.

It runs on Debian's interpreter (/usr/bin/python3, not whichever python3 comes first on PATH): the
packages it needs are Debian's: python3-matplotlib, python3-yaml, python3-pil (scripts/install-deps.sh).

The page is self-contained (every picture a data: URI, the CSS inline, one tiny inline script that
records on load how many pictures loaded, for tests) and opens from disk. Plots: matplotlib (Agg);
thumbnails: Pillow. It is written through a temporary file renamed at the end; nothing else is written.
Exit 0 (prints where the page is), 2 for a folder that is not a run or a malformed run.yaml / stage.yaml
(the message names the file, the line and what is wrong).
"""

import argparse
import base64
import csv
import datetime
import html
import io
import math
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import yaml
    from PIL import Image
    sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
    import legtrack_io
except ImportError as missing:
    sys.exit(f"error: legtrack-report needs Debian's python3-matplotlib, python3-yaml and python3-pil "
             f"({missing}). Run scripts/install-deps.sh")

STATUSES = ("ran", "skipped", "failed", "not_run")
THUMBNAIL_WIDTH = 240     # pixels, overlay and fit thumbnails
FRAMES_PER_CAMERA = 3     # overlay thumbnails per camera and track stage (first, middle, last)
PLOT_DPI = 80


class ReportError(Exception):
    """Bad input: the message names the file, the place, the value and what to do."""


def input_error(where, problem, hint=""):
    message = f"{where}: {problem}" if where else problem
    if hint:
        message += f". {hint}"
    return ReportError(message)


def load_yaml(path, hint):
    """The document of a YAML file, its mappings and lists carrying line numbers (legtrack_io)."""
    try:
        return legtrack_io.load(path)
    except legtrack_io.YamlReadError as error:
        raise input_error(error.where, error.problem, hint) from None


def read_tool_yaml(path):
    """A tool's output YAML (no line numbers needed); (document, None) or (None, the problem)."""
    if not os.path.isfile(path):
        return None, f"{path} is missing"
    try:
        with open(path, encoding="utf-8") as f:
            return yaml.safe_load(f), None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
        return None, f"{path} cannot be read: {' '.join(str(error).split())}"


# ---------------------------------------------------------------------------------------------------
# The run folder: run.yaml and the stamps

class Stage:
    def __init__(self, name, tool, status, seconds, reason, folder):
        self.name = name
        self.tool = tool
        self.status = status
        self.seconds = seconds
        self.reason = reason
        self.folder = folder
        self.stamp = None

    def usable(self):
        """Its outputs can be read: it ran or was skipped (their earlier outputs kept) and has its stamp."""
        return self.stamp is not None and self.status in ("ran", "skipped", "earlier run")

    def why_not(self):
        """Why its outputs are not shown."""
        if self.status == "failed":
            return f"stage {self.name} ({self.tool}) failed: see {self.name}/log.txt"
        if self.status == "not_run":
            return f"stage {self.name} ({self.tool}) did not run (an earlier stage failed or it was not asked for)"
        return f"stage {self.name} ({self.tool}) has no stage.yaml: it did not finish"

    def out_file(self, default):
        """The file the stage's --out named, in its folder (the runner puts it there), else `default`."""
        command = self.stamp.get("command", []) if self.stamp else []
        for i, arg in enumerate(command):
            value = None
            if arg == "--out" and i + 1 < len(command):
                value = command[i + 1]
            elif isinstance(arg, str) and arg.startswith("--out="):
                value = arg[len("--out="):]
            if value and os.path.splitext(value)[1]:
                return os.path.join(self.folder, os.path.basename(value))
        return os.path.join(self.folder, default)


def expect(condition, path, node, key, value, rule, hint):
    if not condition:
        line = node.line_of(key) if hasattr(node, "line_of") else 0
        where = f"{path}:{line}" if line else str(path)
        raise input_error(where, f"{key} = {value!r}: {rule}", hint)


def is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def read_run_yaml(run_dir):
    path = os.path.join(run_dir, "run.yaml")
    if not os.path.isdir(run_dir):
        raise input_error(run_dir, "no such folder", "Give the run folder legtrack-run wrote (its --out)")
    if not os.path.isfile(path):
        raise input_error(run_dir, "not a run folder: it has no run.yaml",
                          "Give the run folder legtrack-run wrote (its --out), or run the pipeline first")
    hint = "run.yaml is legtrack-run's summary of its last invocation: rerun the pipeline to rewrite it"
    doc = load_yaml(path, hint)
    if not isinstance(doc, dict):
        raise input_error(f"{path}:1", "not a run summary: expected a mapping with legtrack_run: 1", hint)
    expect(doc.get("legtrack_run") == 1, path, doc, "legtrack_run", doc.get("legtrack_run"),
           "expected 1 (the run summary's version)", hint)
    for key in ("name", "pipeline"):
        expect(isinstance(doc.get(key, ""), str), path, doc, key, doc.get(key), "expected text", hint)
    expect(is_number(doc.get("seconds", 0)), path, doc, "seconds", doc.get("seconds"), "expected a number", hint)
    stages = doc.get("stages")
    expect(isinstance(stages, list), path, doc, "stages", stages, "expected a list of stages", hint)
    entries = [read_run_entry(path, stages, i, run_dir, hint) for i in range(len(stages))]
    names = [e.name for e in entries]
    for i, name in enumerate(names):
        expect(name not in names[:i], path, stages[i], "stage", name, f"stages[{i}]: listed twice", hint)
    return doc, entries


def read_run_entry(path, stages, i, run_dir, hint):
    entry = stages[i]
    if not isinstance(entry, dict):
        raise input_error(f"{path}:{stages.line_of(i)}", f"stages[{i}] = {entry!r}: expected a mapping "
                          "{stage, tool, status, seconds, reason}", hint)
    name = entry.get("stage")
    expect(isinstance(name, str) and name and "/" not in name and name not in (".", ".."), path, entry,
           "stage", name, f"stages[{i}]: expected the stage's name (its folder's)", hint)
    tool = entry.get("tool")
    expect(isinstance(tool, str) and tool, path, entry, "tool", tool, f"stages[{i}]: expected the tool", hint)
    status = entry.get("status")
    expect(status in STATUSES, path, entry, "status", status,
           f"stages[{i}]: expected one of {', '.join(STATUSES)}", hint)
    seconds = entry.get("seconds", 0)
    expect(is_number(seconds), path, entry, "seconds", seconds, f"stages[{i}]: expected a number", hint)
    reason = entry.get("reason", "")
    expect(isinstance(reason, str), path, entry, "reason", reason, f"stages[{i}]: expected text", hint)
    return Stage(name, tool, status, float(seconds), reason, os.path.join(run_dir, name))


def read_stamp(stage):
    """Reads and checks stage.yaml; None when there is none."""
    path = os.path.join(stage.folder, "stage.yaml")
    if not os.path.isfile(path):
        return None
    hint = (f"stage.yaml is the stamp legtrack-run writes when a stage succeeds: rerun the stage "
            f"(legtrack-run PIPELINE.yaml --only {stage.name} --force)")
    doc = load_yaml(path, hint)
    if not isinstance(doc, dict):
        raise input_error(f"{path}:1", "not a stage stamp: expected a mapping with legtrack_stage: 1", hint)
    expect(doc.get("legtrack_stage") == 1, path, doc, "legtrack_stage", doc.get("legtrack_stage"),
           "expected 1 (the stamp's version)", hint)
    expect(doc.get("stage") == stage.name, path, doc, "stage", doc.get("stage"),
           f"expected '{stage.name}', the stage's folder", hint)
    tool = doc.get("tool")
    expect(isinstance(tool, str) and tool, path, doc, "tool", tool,
           "expected the tool (legtrack-<first word>, then its subcommand)", hint)
    command = doc.get("command")
    expect(isinstance(command, list) and command and all(isinstance(a, str) for a in command), path, doc,
           "command", command, "expected the command as a list of text", hint)
    expect(isinstance(doc.get("options", {}), dict), path, doc, "options", doc.get("options"),
           "expected a mapping", hint)
    inputs = doc.get("inputs", [])
    expect(isinstance(inputs, list) and all(isinstance(i, dict) for i in inputs), path, doc, "inputs", inputs,
           "expected a list of {name, path, sha256}", hint)
    expect(is_number(doc.get("seconds", 0)), path, doc, "seconds", doc.get("seconds"), "expected a number", hint)
    for key in ("version", "hash"):
        expect(isinstance(doc.get(key, ""), str), path, doc, key, doc.get(key), "expected text", hint)
    return doc


def read_run(run_dir):
    """run.yaml and every stage's stamp; stages with a stamp that run.yaml does not list come last."""
    summary, stages = read_run_yaml(run_dir)
    listed = {s.name for s in stages}
    for name in sorted(os.listdir(run_dir)):
        if name not in listed and os.path.isfile(os.path.join(run_dir, name, "stage.yaml")):
            stages.append(Stage(name, "?", "earlier run", 0.0, "not in run.yaml: from an earlier run",
                                os.path.join(run_dir, name)))
    for stage in stages:
        stage.stamp = read_stamp(stage)
        if stage.stamp is not None:
            stage.tool = stage.stamp["tool"]
            if stage.status == "earlier run":
                stage.seconds = float(stage.stamp.get("seconds", 0))
    return summary, stages


# ---------------------------------------------------------------------------------------------------
# HTML helpers

def esc(value):
    if isinstance(value, datetime.datetime):  # YAML reads 2026-12-25T09:10:11Z as a time
        value = value.isoformat().replace("+00:00", "Z")
    return html.escape(str(value))


def number(value, digits=2):
    """A cell: the value shown to `digits` decimals, its exact value in data-value."""
    if value is None:
        return "<td></td>"
    if not is_number(value) or not math.isfinite(value):
        return f"<td>{esc(value)}</td>"
    return f'<td class="num" data-value="{value!r}">{value:.{digits}f}</td>'


def table(header, rows, attributes=""):
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(row) + "</tr>" for row in rows)
    return f"<table{attributes}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def cell(value):
    return f"<td>{esc(value)}</td>"


def note(text):
    return f'<p class="note">{esc(text)}</p>'


def image_tag(data, mime, alt, css_class=""):
    uri = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
    klass = f' class="{css_class}"' if css_class else ""
    return f'<img{klass} src="{uri}" alt="{esc(alt)}">'


def figure(image, caption):
    return f"<figure>{image}<figcaption>{esc(caption)}</figcaption></figure>"


def png_file_tag(path, alt):
    with open(path, "rb") as f:
        return image_tag(f.read(), "image/png", alt, "picture")


def thumbnail_tag(path, alt):
    """A picture file downscaled to THUMBNAIL_WIDTH pixels, as a JPEG data URI."""
    with Image.open(path) as picture:
        picture = picture.convert("RGB")
        if picture.width > THUMBNAIL_WIDTH:
            height = max(1, round(picture.height * THUMBNAIL_WIDTH / picture.width))
            picture = picture.resize((THUMBNAIL_WIDTH, height), Image.LANCZOS)
        buffer = io.BytesIO()
        picture.save(buffer, format="JPEG", quality=80)
    return image_tag(buffer.getvalue(), "image/jpeg", alt, "thumb")


def section(anchor, title, body):
    return f'<section id="{anchor}"><h2>{esc(title)}</h2>{body}</section>'


def stages_of(stages, *tools):
    return [s for s in stages if s.tool in tools]


def unusable_notes(stages):
    return "".join(note(s.why_not()) for s in stages if not s.usable())


def absent_note(*tools):
    names = " or ".join(f"'{t}'" for t in tools)
    return note(f"This run has no {names} stage.")


# ---------------------------------------------------------------------------------------------------
# Sections

def run_section(summary, stages, page_dir):
    rows = []
    for s in stages:
        log = os.path.join(s.folder, "log.txt")
        link = (f'<a href="{esc(os.path.relpath(log, page_dir))}">log</a>' if os.path.isfile(log) else "")
        rows.append([cell(s.name), cell(s.tool), f'<td class="status {esc(s.status.replace(" ", "_"))}">'
                     f"{esc(s.status)}</td>", number(s.seconds, 1), cell(s.reason), f"<td>{link}</td>"])
    head = (f"<p>Pipeline <code>{esc(summary.get('pipeline', ''))}</code>, started "
            f"{esc(summary.get('started', ''))}, {float(summary.get('seconds', 0)):.1f} s in all.</p>")
    versions = sorted({str(s.stamp.get("version")) for s in stages if s.stamp and s.stamp.get("version")})
    if versions:
        head += f"<p>Programs: {esc('; '.join(versions))}.</p>"
    return section("run", "Stages", head + table(["stage", "tool", "status", "time (s)", "why", ""], rows,
                                               ' id="run-table"'))


def calibration_section(stages):
    calibrations = stages_of(stages, "calibrate")
    compares = [s for s in stages_of(stages, "calibrate compare") if s.usable()]
    body = unusable_notes(calibrations + stages_of(stages, "calibrate compare"))
    if not calibrations:
        body += absent_note("calibrate")
    for stage in (s for s in calibrations if s.usable()):
        mine = [c for c in compares if compares_stage(c, stage, len(calibrations))]
        body += guarded(stage, calibration_of, stage, mine)
    return section("calibration", "Calibration", body)


def compares_stage(compare, calibration, num_calibrations):
    """Whether a `calibrate compare` stage compares this calibration's rig (its command names a file of it)."""
    folder = os.path.abspath(calibration.folder) + os.sep
    command = compare.stamp.get("command", [])
    return num_calibrations == 1 or any(os.path.abspath(a).startswith(folder) for a in command[1:])


def by_name(doc):
    """{camera name: entry} of a document's `cameras:` list."""
    cameras = doc.get("cameras", []) if isinstance(doc, dict) else []
    return {c.get("name"): c for c in cameras if isinstance(c, dict)}


def calibration_of(stage, compares):
    """The camera table (intrinsics, RMS, errors against the true rig) and the coverage pictures."""
    rig_path = stage.out_file("rig.yaml")
    rig, problem = read_tool_yaml(rig_path)
    if problem or not isinstance(rig, dict) or not isinstance(rig.get("cameras"), list):
        return note(f"stage {stage.name}: {problem or rig_path + ' holds no cameras'}")
    stem = os.path.splitext(rig_path)[0]
    report, report_problem = read_tool_yaml(stem + "_report.yaml")
    problems = [report_problem] if report_problem else []
    compared = {}
    for c in compares:
        doc, compare_problem = read_tool_yaml(c.out_file("compare.yaml"))
        problems += [compare_problem] if compare_problem else []
        compared.update(by_name(doc))
    header = ["camera", "fx (px)", "fy (px)", "cx (px)", "cy (px)", "RMS (px)", "observations"]
    if compares:
        header += ["focal error (%)", "principal point error (px)", "centre error (mm)", "rotation error (deg)"]
    rms = by_name(report)
    rows = [camera_row(cam, rms.get(cam.get("name"), {}), compared.get(cam.get("name"), {}) if compares else None)
            for cam in rig["cameras"] if isinstance(cam, dict)]
    names = [cam.get("name") for cam in rig["cameras"] if isinstance(cam, dict)]
    pictures = [figure(png_file_tag(f"{stem}_coverage_{n}.png", f"coverage {n}"), f"{n}: where the target was seen")
                for n in names if os.path.isfile(f"{stem}_coverage_{n}.png")]
    body = f"<h3>{esc(stage.name)}</h3>" + table(header, rows, ' class="calibration"')
    if compares:
        body += note("Errors against the true rig: " + ", ".join(c.name for c in compares) +
                     " (focal: the larger of fx, fy; principal point: the offset's length).")
    body += "".join(note(p) for p in problems)
    return body + (f'<div class="pictures">{"".join(pictures)}</div>' if pictures else "")


def camera_row(cam, report, truth):
    """One camera: K from rig.yaml, RMS from the report, and with `truth` (compare.yaml's entry) its errors."""
    k = list(cam.get("K", []))[:4] + [None] * 4
    row = [cell(cam.get("name", "?"))] + [number(v, 1) for v in k[:4]]
    row += [number(report.get("rms_px"), 3), cell(report.get("observations", ""))]
    if truth is not None:
        focal = [abs(v) for v in truth.get("focal_percent", []) if is_number(v)]
        point = truth.get("principal_point_px", [])
        row += [number(max(focal) if focal else None, 3),
                number(math.hypot(*point) if len(point) == 2 and all(map(is_number, point)) else None),
                number(truth.get("centre_error_mm"), 2), number(truth.get("rotation_deg"), 3)]
    return row


def guarded(stage, render, *args):
    """render(*args), or a note naming the stage when one of its outputs holds something unexpected."""
    try:
        return render(*args)
    except (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError) as error:
        print(f"legtrack-report: warning: stage {stage.name}: {error!r}", file=sys.stderr)
        return note(f"stage {stage.name}: its outputs could not be read ({error!r})")


def prior_section(stages):
    priors = [s for s in stages if s.tool in ("prior build", "prior info") or (s.tool == "convert" and built_prior(s))]
    body = unusable_notes(priors)
    if not priors:
        body += absent_note("prior build", "prior info", "convert")
    rows = []
    for stage in (s for s in priors if s.usable()):
        try:
            if stage.tool == "prior info":
                rows.append(prior_from_info(stage))
            else:
                own = stage.tool == "prior build"  # convert writes prior.yaml into its folder
                rows.append(prior_from_yaml(stage, stage.out_file("prior.yaml") if own
                                            else os.path.join(stage.folder, "prior.yaml")))
        except (ValueError, TypeError, AttributeError) as error:
            rows.append(f"stage {stage.name}: its prior could not be read ({error!r})")
    problems = [r for r in rows if isinstance(r, str)]
    rows = [r for r in rows if not isinstance(r, str)]
    if rows:
        body += table(["stage", "from", "samples N", "dimensions", "sigma (rad)", "sigma (deg)", "rule"], rows,
                      ' class="prior"')
    return section("prior", "Prior", body + "".join(note(p) for p in problems))


def built_prior(convert):
    """Whether a convert stage belongs in the prior's section: it built a prior (or its outputs are missing)."""
    return not convert.usable() or os.path.isfile(os.path.join(convert.folder, "prior.yaml"))


def prior_from_yaml(stage, path):
    doc, problem = read_tool_yaml(path)
    if problem or not isinstance(doc, dict) or not is_number(doc.get("sigma")):
        return f"stage {stage.name}: {problem or path + ' is not a prior file (no sigma)'}"
    sigma = doc["sigma"]
    return [cell(stage.name), cell(os.path.basename(path)), cell(doc.get("num_samples", "")),
            cell(len(doc.get("joint_names", []))), number(sigma, 5), number(math.degrees(sigma), 3),
            cell(doc.get("sigma_rule", ""))]


def prior_from_info(stage):
    """`legtrack-prior info`'s printout: 'samples: N ...', 'joints (D): ...', 'sigma: S rad ... (rule R)'."""
    path = os.path.join(stage.folder, "log.txt")
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as error:
        return f"stage {stage.name}: {path} cannot be read ({error})"
    found = {}
    for line in lines:
        words = line.split()
        if line.startswith("samples: ") and len(words) > 1:
            found["samples"] = words[1]
        elif line.startswith("joints (") and ")" in line:
            found["dimensions"] = line[len("joints ("):line.index(")")]
        elif line.startswith("sigma: ") and len(words) > 1:
            found["sigma"] = words[1]
            found["rule"] = line.rsplit("(rule ", 1)[1].rstrip(")") if "(rule " in line else ""
    if "sigma" not in found:
        return f"stage {stage.name}: {path} holds no 'sigma:' line of legtrack-prior info"
    try:
        sigma = float(found["sigma"])
    except ValueError:
        return f"stage {stage.name}: {path}: sigma '{found['sigma']}' is not a number"
    return [cell(stage.name), cell("log.txt"), cell(found.get("samples", "")), cell(found.get("dimensions", "")),
            number(sigma, 5), number(math.degrees(sigma), 3), cell(found.get("rule", ""))]


def fit_section(stages):
    fits = stages_of(stages, "fit")
    body = unusable_notes(fits)
    if not fits:
        body += absent_note("fit")
    for stage in (s for s in fits if s.usable()):
        body += guarded(stage, fit_of, stage)
    return section("fit", "First pose", body)


def fit_of(stage):
    path = os.path.join(stage.folder, "fit.yaml")
    doc, problem = read_tool_yaml(path)
    if problem or not isinstance(doc, dict):
        return note(f"stage {stage.name}: {problem or path + ' is not a fit summary'}")
    model = doc.get("model", {}) if isinstance(doc.get("model"), dict) else {}
    body = f"<h3>{esc(stage.name)}</h3><p>Model route: {esc(model.get('route', '?'))}.</p>"
    cameras = doc.get("cameras")
    if not isinstance(cameras, dict):
        return body + note("A model only: no session, no first pose.")
    rows = [[cell(name), cell("yes" if c.get("used") else "no"), number(c.get("silhouette_iou"), 3),
             number(c.get("confidence"), 3), number(c.get("region_score"), 3), cell(c.get("note", ""))]
            for name, c in cameras.items() if isinstance(c, dict)]
    body += f"<p>Frame {esc(doc.get('frame', '?'))}, fit score {esc(round_or(doc.get('fit_score')))}.</p>"
    body += table(["camera", "used", "silhouette IoU", "confidence", "region score", "note"], rows, ' class="fit"')
    candidates = [c for c in doc.get("candidates", []) if isinstance(c, dict)]
    chosen = next((c for c in candidates if c.get("chosen")), None)
    if chosen:
        body += (f"<p>Chosen of {len(candidates)} candidates: {esc(chosen.get('posture', '?'))} at heading "
                 f"{esc(chosen.get('heading_deg', '?'))} deg (fit score {esc(round_or(chosen.get('fit_score')))}, "
                 f"edge support {esc(round_or(chosen.get('edge_support')))}).</p>")
    overlays = os.path.join(stage.folder, "overlays")
    pictures = [figure(thumbnail_tag(os.path.join(overlays, f), f"fit {f}"), os.path.splitext(f)[0])
                for f in sorted_files(overlays, ".png")]
    return body + (f'<div class="pictures">{"".join(pictures)}</div>' if pictures else "")


def round_or(value, digits=3):
    return f"{value:.{digits}f}" if is_number(value) else "?"


def sorted_files(folder, suffix):
    return sorted(f for f in os.listdir(folder) if f.endswith(suffix)) if os.path.isdir(folder) else []


# ---------------------------------------------------------------------------------------------------
# The evaluation: curves and error tables

def read_csv_columns(path):
    """{column: [float]} of a CSV file whose first non-comment line is its header."""
    with open(path, encoding="utf-8", newline="") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#")) if r]
    header, data = rows[0], rows[1:]
    return {name: [float(r[i]) for r in data] for i, name in enumerate(header)}


def evaluation_section(stages):
    evaluations = stages_of(stages, "evaluate")
    curves, errors = unusable_notes(evaluations), unusable_notes(evaluations)
    if not evaluations:
        curves += absent_note("evaluate")
        errors += absent_note("evaluate")
    for stage in (s for s in evaluations if s.usable()):
        path = os.path.join(stage.folder, "evaluation.yaml")
        doc, problem = read_tool_yaml(path)
        if problem or not isinstance(doc, dict) or not isinstance(doc.get("runs"), list) or not doc["runs"]:
            message = note(f"stage {stage.name}: {problem or path + ' holds no runs'}")
            curves += message
            errors += message
            continue
        curves += guarded(stage, angle_curves, stage, doc, stages)
        errors += guarded(stage, error_tables, stage, doc)
    return (section("angles", "Joint angles against the reference", curves) +
            section("errors", "Errors", errors))


def tracked_angles(stage, run, stages):
    """The run's tracked angles.csv: the path evaluate read, else the same file in a track stage's folder."""
    source = str(run.get("source", ""))
    if os.path.isfile(source):
        return source
    parent = os.path.basename(os.path.dirname(source))
    for s in stages_of(stages, "track"):
        if s.name == parent and os.path.isfile(os.path.join(s.folder, "angles.csv")):
            return os.path.join(s.folder, "angles.csv")
    return None


def run_curves(stage, run, stages, joints):
    """(reference times, {joint: tracked deg}, {joint: tracked - error}) at the run's compared frames."""
    label = run.get("label", "?")
    angles_path = tracked_angles(stage, run, stages)
    errors_path = os.path.join(stage.folder, f"errors_{label}.csv")
    if angles_path is None or not angles_path.endswith(".csv") or not os.path.isfile(errors_path):
        return None
    tracked = read_csv_columns(angles_path)
    err = read_csv_columns(errors_path)
    row_of = {int(f): i for i, f in enumerate(tracked.get("frame", []))}
    rows = [(i, row_of[int(f)]) for i, f in enumerate(err["frame"]) if int(f) in row_of]
    times = [err["reference_time"][i] for i, _ in rows]
    values, reference = {}, {}
    for j in joints:
        if j in tracked and f"{j}_error_deg" in err:
            values[j] = [math.degrees(tracked[j][r]) for _, r in rows]
            reference[j] = [v - err[f"{j}_error_deg"][i] for v, (i, _) in zip(values[j], rows)]
    return times, values, reference


def reference_curves(doc, joints, span):
    """The reference file's angles (degrees) over the compared span, when it is an angles.csv one can read."""
    ref = doc.get("reference", {}) if isinstance(doc.get("reference"), dict) else {}
    path = str(ref.get("path", ""))
    if ref.get("format") != "angles.csv" or not os.path.isfile(path):
        return None
    columns = read_csv_columns(path)
    keep = [i for i, t in enumerate(columns["time"]) if span[0] - 1e-9 <= t <= span[1] + 1e-9]
    return ([columns["time"][i] for i in keep],
            {j: [math.degrees(columns[j][i]) for i in keep] for j in joints if j in columns})


def angle_curves(stage, doc, stages):
    runs = [r for r in doc["runs"] if isinstance(r, dict)]
    joints = list((runs[0].get("joints_deg") or {}).keys())
    curves, skipped = [], []
    for run in runs:
        label = str(run.get("label", "?"))
        try:
            data = run_curves(stage, run, stages, joints)
        except (OSError, ValueError, KeyError, IndexError) as error:
            skipped.append(f"{label} ({error})")
            continue
        if data and data[0]:
            curves.append((label, data))
        else:
            skipped.append(label)
    body = f"<h3>{esc(stage.name)}</h3>"
    if skipped:
        body += note("Not drawn (no tracked angles.csv or errors file to read): " + ", ".join(skipped))
    if not curves or not joints:
        return body
    times = [t for _, d in curves for t in d[0]]
    try:
        reference = reference_curves(doc, joints, (min(times), max(times)))
    except (OSError, ValueError, KeyError) as error:
        reference, body = None, body + note(f"reference not read ({error}): drawn from the first run's errors")
    if reference is None:
        reference = (curves[0][1][0], curves[0][1][2])
    return body + figure(image_tag(draw_panels(joints, reference, curves), "image/png", f"joint angles {stage.name}",
                                   "plot"),
                         "Every tracked run (colours) against the reference (black), degrees, at the compared frames")


def draw_panels(joints, reference, curves):
    """PNG bytes: one panel per joint, the reference (times, {joint: deg}) in black, each run in its colour."""
    columns = 3
    rows = math.ceil(len(joints) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 2.4 * rows), squeeze=False, sharex=True)
    for k, joint in enumerate(joints):
        ax = axes[k // columns][k % columns]
        if joint in reference[1]:
            ax.plot(reference[0], reference[1][joint], color="black", linewidth=2, label="reference")
        for label, (t, values, _) in curves:
            if joint in values:
                ax.plot(t, values[joint], linewidth=1.2, label=label)
        ax.set_title(joint, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for k in range(len(joints), rows * columns):
        axes[k // columns][k % columns].axis("off")
    axes[0][0].legend(fontsize=7)
    fig.supxlabel("reference time (s)", fontsize=9)
    fig.supylabel("angle (deg)", fontsize=9)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=PLOT_DPI)
    plt.close(fig)
    return buffer.getvalue()


def error_tables(stage, doc):
    """Per joint the RMSE of every run, their mean, the pelvis, the loss of track, frames and alignment."""
    runs = [r for r in doc["runs"] if isinstance(r, dict)]
    joints = list((runs[0].get("joints_deg") or {}).keys())

    def rmse(r, key):
        return (r.get(key) or {}).get("rmse")

    rows = [metric_row(j, runs, j, lambda r, j=j: ((r.get("joints_deg") or {}).get(j) or {}).get("rmse"))
            for j in joints]
    rows.append(metric_row("mean", runs, "mean", lambda r: r.get("mean_rmse_deg")))
    rows.append(metric_row("pelvis position (mm)", runs, "pelvis_mm",
                           lambda r: scaled(rmse(r, "pelvis_distance_m"), 1000.0), 1))
    rows.append(metric_row("pelvis orientation (deg)", runs, "pelvis_deg", lambda r: rmse(r, "pelvis_orientation_deg")))
    rows.append([cell("loss of track")] + [cell(loss_text(r)) for r in runs])
    rows.append([cell("frames compared")] +
                [cell(f"{r.get('compared_frames', '?')} of {r.get('tracked_frames', '?')}") for r in runs])
    rows.append([cell("alignment")] +
                [cell(f"{r.get('alignment', '?')}, lag {round_or(r.get('lag_s'), 4)} s") for r in runs])
    caption = (f"<h3>{esc(stage.name)}</h3><p>RMSE per joint, degrees (tracked - reference); the pelvis "
               f"position in mm, its orientation in degrees; loss of track: a knee off by more than "
               f"{esc((doc.get('options') or {}).get('loss_threshold', '?'))} deg.</p>")
    header = ["quantity"] + [str(r.get("label", "?")) for r in runs]
    return caption + table(header, rows, f' class="errors" data-stage="{esc(stage.name)}"')


def metric_row(title, runs, quantity, value_of, digits=2):
    """A row of number cells, each carrying its run and quantity (data-run, data-quantity) for readers."""
    return [cell(title)] + [
        number(value_of(r), digits).replace(
            "<td", f'<td data-run="{esc(r.get("label", "?"))}" data-quantity="{esc(quantity)}"', 1)
        for r in runs]


def scaled(value, factor):
    return value * factor if is_number(value) else value


def loss_text(run):
    loss = run.get("loss_of_track") or {}
    if not loss.get("lost"):
        return "none"
    return (f"lost from frame {loss.get('first_frame', '?')} ({round_or(loss.get('first_time'))} s); "
            f"{loss.get('frames_over', '?')} frames over: {loss.get('ranges', '')}")


def overlay_section(stages):
    tracks = stages_of(stages, "track")
    body = unusable_notes(tracks)
    if not tracks:
        body += absent_note("track")
    for stage in (s for s in tracks if s.usable()):
        body += f"<h3>{esc(stage.name)}</h3>" + guarded(stage, overlays_of, stage)
    return section("overlays", "Overlays", body)


def overlays_of(stage):
    """The first, middle and last overlay picture of each camera folder in <stage>/overlays/."""
    overlays = os.path.join(stage.folder, "overlays")
    cameras = sorted(c for c in os.listdir(overlays) if os.path.isdir(os.path.join(overlays, c))) \
        if os.path.isdir(overlays) else []
    rows = []
    for camera in cameras:
        pictures = [figure(thumbnail_tag(os.path.join(overlays, camera, f), f"{stage.name} {camera} {f}"),
                           f"{camera} frame {os.path.splitext(f)[0]}")
                    for f in pick_evenly(sorted_files(os.path.join(overlays, camera), ".png"), FRAMES_PER_CAMERA)]
        if pictures:  # one row per camera
            rows.append(f'<div class="pictures">{"".join(pictures)}</div>')
    if not rows:
        return note(f"stage {stage.name}: no overlay pictures in {overlays} (legtrack-track --overlay-every 0?)")
    return "".join(rows)


def pick_evenly(items, count):
    if len(items) <= count:
        return items
    return [items[round(i * (len(items) - 1) / (count - 1))] for i in range(count)]


# ---------------------------------------------------------------------------------------------------
# The page

STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1300px; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; margin-top: 1.6em; } h3 { font-size: 1.05em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; }
th { background: #f0f0f0; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.status.ran { color: #0a6; } td.status.skipped { color: #777; } td.status.failed { color: #c00; font-weight: bold; }
td.status.not_run { color: #c60; }
.note { color: #a50; } .pictures { display: flex; flex-wrap: wrap; gap: 0.6em; }
figure { margin: 0.3em; } figcaption { font-size: 0.8em; color: #555; }
img.plot { max-width: 100%; } img.thumb { border: 1px solid #ccc; } img.picture { width: 360px; }
#image-check { display: none; }
"""

# Counts on load the pictures that loaded (naturalWidth > 0) and names those that did not.
CHECK_SCRIPT = """
window.addEventListener("load", function () {
  var images = document.images, loaded = 0, failed = [];
  for (var i = 0; i < images.length; ++i) {
    if (images[i].complete && images[i].naturalWidth > 0) { ++loaded; } else { failed.push(images[i].alt); }
  }
  var check = document.getElementById("image-check");
  check.setAttribute("data-total", images.length);
  check.setAttribute("data-loaded", loaded);
  check.setAttribute("data-failed", failed.join("|"));
  check.textContent = loaded + " of " + images.length + " pictures loaded";
});
"""


def page(run_dir, summary, stages, page_dir):
    name = summary.get("name") or os.path.basename(os.path.abspath(run_dir))
    written = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    body = "".join([
        run_section(summary, stages, page_dir),
        calibration_section(stages),
        prior_section(stages),
        fit_section(stages),
        evaluation_section(stages),
        overlay_section(stages),
    ])
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>legtrack run {esc(name)}'
            f"</title><style>{STYLE}</style></head><body><h1>legtrack run: {esc(name)}</h1>"
            f"<p>Run folder <code>{esc(os.path.abspath(run_dir))}</code>; report written {written}.</p>"
            f'{body}<p id="image-check" data-total="" data-loaded="" data-failed=""></p>'
            f"<script>{CHECK_SCRIPT}</script></body></html>\n")


def check_output(path):
    """Fails, naming the path, where the page cannot be written (a folder, a file as a parent, read-only)."""
    if os.path.isdir(path):
        raise input_error(path, "is a folder", "Give --out a file name, e.g. report.html")
    ancestor = os.path.dirname(os.path.abspath(path))
    while not os.path.exists(ancestor):
        ancestor = os.path.dirname(ancestor)
    if not os.path.isdir(ancestor):
        raise input_error(path, f"cannot be written: {ancestor} is a file, not a folder", "Give another --out")
    if not os.access(ancestor, os.W_OK):
        raise input_error(path, f"cannot be written: {ancestor} is not writable (read-only?)", "Give another --out")


def write_atomically(path, text):
    try:
        legtrack_io.write_atomically(path, lambda f: f.write(text), make_folder=True)
    except legtrack_io.WriteError as error:
        hint = "Check the path, its permissions and the free space" if error.opening else \
            "Check the free space and the permissions"
        raise input_error(path, f"cannot be written ({error.strerror})", hint) from None


def main(argv):
    parser = argparse.ArgumentParser(prog="legtrack-report", description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", metavar="RUN_DIR", help="the run folder legtrack-run wrote")
    parser.add_argument("--out", metavar="FILE", help="the page to write (default RUN_DIR/report/index.html)")
    args = parser.parse_args(argv[1:])
    out = args.out or os.path.join(args.run_dir, "report", "index.html")
    try:
        summary, stages = read_run(args.run_dir)
        check_output(out)
        write_atomically(out, page(args.run_dir, summary, stages, os.path.dirname(os.path.abspath(out))))
    except ReportError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
