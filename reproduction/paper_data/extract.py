"""Extract the data figures of Dury & Ristow (1998) from the LaTeX picture code of the paper.

The paper's plots were made by gnuplot's ``eepic`` terminal: every figure is a ``picture``
environment whose frame, tick marks, tick labels, legend and data are ``\\path``, ``\\put`` and
``\\drawline`` commands at integer picture coordinates. This script

1. finds every ``figure`` environment (by its ``\\label``), keeps the first (printed) copy and
   checks that the end-matter copy, if any, is identical;
2. in each picture finds the frame (the closed 5-point path), the tick marks (short paths
   starting on the frame) and their numeric labels, and fits a linear (or, if the labels are
   powers of ten, logarithmic) map from picture units to data units, reporting the residual;
3. splits the remaining drawing into legend groups (a legend text followed by its sample line;
   everything up to the next legend belongs to it), recognises error bars (a vertical path with
   two caps), point markers (``\\put`` of a symbol, duplicates removed), polylines (joined
   across the pieces gnuplot splits them into) and their line state (thin/thick/Thick, solid or
   dashed), and names each series after its legend text;
4. writes one CSV per data figure in physical units, a ``manifest.csv`` and ``README.md``; and,
   with ``--plot DIR``, redraws each extracted figure to ``DIR/<slug>.png`` for comparison with
   the paper.

Usage (from the repository root)::

    python3 reproduction/paper_data/extract.py [TEX] [--out DIR] [--plot PNGDIR] [--check]

``TEX`` defaults to ``../shared/paper/dury_ristow_1998.tex`` relative to the repository root.
``--check`` compares freshly extracted tables with the files in ``--out`` instead of writing.
Only the standard library and numpy are needed (matplotlib for ``--plot``).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[1]
DEFAULT_TEX = REPO_ROOT / ".." / "shared" / "paper" / "dury_ristow_1998.tex"

#: Point-marker symbols of gnuplot's LaTeX terminals (TeX source -> short name).
MARKERS = {
    r"$\Diamond$": "Diamond",
    r"$\diamond$": "diamond",
    r"$+$": "plus",
    r"$\Box$": "Box",
    r"$\times$": "times",
    r"$\triangle$": "triangle",
    r"$\star$": "star",
    r"$\circ$": "circle",
    r"$\bullet$": "bullet",
    r"$\ast$": "ast",
}

#: Matplotlib look-alikes for the markers and line weights (only for ``--plot``).
MPL_MARKER = {
    "Diamond": "D",
    "diamond": "d",
    "plus": "+",
    "Box": "s",
    "times": "x",
    "triangle": "^",
    "star": "*",
    "circle": "o",
    "bullet": "o",
    "ast": "*",
}
MPL_WIDTH = {"thin": 0.8, "thick": 1.6, "Thick": 2.6}

TICK_MAX_LEN = 30  #: longest path [picture units] still taken for a tick mark
LABEL_TOL = 3  #: largest offset [picture units] between a tick and its label's anchor


# --------------------------------------------------------------------------------------------
# Per-figure knowledge that the drawing does not carry: what the axes mean physically, the
# names of series that have no legend entry, and what the caption says about the ordering.
# --------------------------------------------------------------------------------------------
FIGURES = {
    "density": dict(
        slug="volume_fraction_profile",
        title="Volume fraction per shell, f = 66.4 %, r = 0.75 mm, R = 1.5 mm, 2.5 revolutions",
        x=("r_cm", 1.0, "distance from the drum axis [cm] (axis 'distance[cm]')"),
        y=("eta", 1.0, "volume (packing) fraction of the shell (axis '$\\eta$')"),
        caveats=[
            "The 11 points are spaced by 0.292 cm = (D/2)/12 and start at 0.144 cm, not at the "
            "shell centres (i - 1/2) D/(2n) with D/(2n) = 0.318 cm for n = 11 that the text "
            "describes; the x values are given as drawn.",
            "Series identified by marker and line weight: small = Diamond/thin, "
            "large = plus/thick, total = Box/Thick (text: small Diamond, large +, total Box).",
        ],
    ),
    "q_time_series": dict(
        slug="q_time_series",
        title="Order parameter q(t), r = 1.0 mm, R = 1.5 mm",
        x=("t_s", 1.0, "time [s] (axis 't[s]')"),
        y=("q", 1.0, "order parameter q (axis 'q(t)')"),
        unlabelled=["fit"],
        overlays=[
            ("text: 0.644 (1 - exp(-t / 6.1 s))", lambda t: 0.644 * (1 - np.exp(-t / 6.1))),
        ],
        caveats=[
            "'fit' has no legend entry: it is the smooth thin line drawn after the 80 % series "
            "(the text: the fit q_inf (1 - exp(-t/t_c)) 'was added in Fig.'). It starts at "
            "q = 0 at t = 1.85 s and saturates at 0.690: it is 0.690 (1 - exp(-(t - 1.85 s) / "
            "5.43 s)), NOT the 0.644 (1 - exp(-t / 6.1 s)) stated in the text (up to 0.17 "
            "apart at t = 2 s, 0.047 at t = 35 s). The 50 % data themselves saturate near "
            "0.70 (the q_inf-vs-filling figure gives 0.644 at 50 %).",
            "The 80 % series stops at t = 18.9 s (as drawn).",
            "Both data series start at t = 1.48 s; gnuplot repeated each series' first point, "
            "the duplicate is dropped.",
        ],
    ),
    "q_max": dict(
        slug="q_inf_vs_filling",
        title="Final segregation q_inf against filling fraction, small concentration 50 %",
        x=("f_percent", 1.0, "volume filling fraction of the drum [%]"),
        y=("q_inf", 1.0, "final amount of segregation q_inf (axis '$q_\\infty$')"),
        caveats=[
            "Legend labels are the small-bead radius r (R = 1.5 mm): 0.75 mm, 1.0 mm, 1.25 mm "
            "= size ratio Phi 0.5, 0.67, 0.83.",
            "Every marker is drawn twice in the source; duplicates are dropped.",
            "Error bars clipped by the frame: 0.75mm at f = 9.0 % (lower end at q = 0) and at "
            "f = 66.4 % (upper end at q = 1); y_err is the larger, unclipped half-length.",
        ],
    ),
    "q_time": dict(
        slug="n_c_vs_filling",
        title="Characteristic number of revolutions n_c = Omega t_c / (2 pi), small conc. 50 %",
        x=("f_percent", 1.0, "volume filling fraction of the drum [%]"),
        y=("n_c", 1.0, "characteristic number of revolutions n_c (axis '$n_c$')"),
        caveats=[
            "Legend labels are the small-bead radius r (R = 1.5 mm).",
            "Every marker is drawn twice in the source; duplicates are dropped.",
        ],
    ),
    "critical": dict(
        slug="q_inf_vs_size_ratio",
        title="Final segregation q_inf against size ratio Phi = r/R, f = 50 %, conc. 50 %",
        x=("Phi", 1.0, "size ratio Phi = r / R (axis '$\\Phi$')"),
        y=("q_inf", 1.0, "final amount of segregation q_inf (axis '$q_\\infty$')"),
        unlabelled=["Phi_T"],
        overlays=[("text: 1.6 (1.00 - Phi)", lambda x: np.clip(1.6 * (1.0 - x), 0, 1))],
        caveats=[
            "'Phi_T' has no legend entry: it is the vertical dashed line (\\dashline) that the "
            "caption says denotes Phi_T = (2 - sqrt 3)/sqrt 3 = 0.1547; two points (its ends).",
            "'fit' is the dashed (\\drawline[-50]) line c (Phi_0 - Phi), clipped by the frame "
            "at q_inf = 1 and q_inf = 0.",
        ],
    ),
    "theta_rolling": dict(
        slug="angle_of_repose_vs_rolling",
        title="Angle of repose against rolling resistance r0",
        x=("r0_mm", 10.0, "rolling resistance r0 [mm] (axis '$r_0[cm]$', converted cm -> mm)"),
        y=("theta_deg", 1.0, "angle of repose [degrees] (axis '$\\Theta$')"),
        multi=["mu=0.1", "mu=0.2", "mu=0.3"],
        caveats=[
            "Each legend entry (bead radius) has three polylines; the caption assigns "
            "mu = 0.1, 0.2, 0.3 'from bottom to top', so they are named in order of their mean "
            "angle.",
            "The legend says R (radius), the caption 'particle diameter'; as in the rest of "
            "the paper (and SPEC.md) they are taken as radii.",
            "Markers and error bars are drawn apart from the polylines; each is attached to "
            "the polyline vertex it sits on.",
        ],
    ),
}


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------
@dataclass
class Element:
    """One drawing command of a picture, in picture units."""

    kind: str  #: "path", "text" or "marker"
    index: int  #: position in the picture's command sequence
    weight: str = "thin"  #: line state when drawn: "thin", "thick" or "Thick"
    dash: str = "solid"  #: "solid", or the dashing command, e.g. "drawline[-50]"
    points: list[tuple[float, float]] = field(default_factory=list)
    text: str = ""  #: label text (kind "text") or marker name (kind "marker")
    align: str = ""  #: makebox alignment of a text, e.g. "r", "l" or ""

    @property
    def xy(self) -> tuple[float, float]:
        return self.points[0]


def strip_comments(tex: str) -> str:
    """Remove TeX comments (an unescaped % to the end of the line)."""
    return re.sub(r"(?<!\\)%[^\n]*", "", tex)


def clean_tex(text: str) -> str:
    """A legend text as plain text: '50\\% filled' -> '50% filled', '$\\Phi$' -> 'Phi'."""
    t = text.replace("\\%", "%").replace("$", "")
    t = re.sub(r"\\([A-Za-z]+)", r"\1", t)
    return " ".join(t.replace("{", "").replace("}", "").split())


def balanced(s: str, i: int) -> tuple[str, int]:
    """The content of the brace group opening at s[i] == '{', and the index after it."""
    if s[i] != "{":
        raise ValueError(f"expected '{{' at {i}: {s[i : i + 20]!r}")
    depth = 0
    for j in range(i, len(s)):
        if s[j] == "{":
            depth += 1
        elif s[j] == "}":
            depth -= 1
            if depth == 0:
                return s[i + 1 : j], j + 1
    raise ValueError("unbalanced braces")


_NUM = r"[-+]?\d*\.?\d+(?:[eE][-+]?\d+)?"
_PAIR = re.compile(rf"\s*\(\s*({_NUM})\s*,\s*({_NUM})\s*\)")


def read_pairs(s: str, i: int) -> tuple[list[tuple[float, float]], int]:
    """Consecutive '(x,y)' pairs starting at s[i]; returns them and the index after them."""
    pts = []
    while True:
        m = _PAIR.match(s, i)
        if not m:
            return pts, i
        pts.append((float(m.group(1)), float(m.group(2))))
        i = m.end()


def classify_box(content: str) -> tuple[str, str, str]:
    """(kind, text, align) of a \\put's content: a marker symbol, a text, or 'other'."""
    m = re.search(r"\\makebox\(\s*0\s*,\s*0\s*\)\s*(?:\[(\w*)\])?\s*\{", content)
    if not m:
        return "other", content.strip(), ""
    text, _ = balanced(content, m.end() - 1)
    align = m.group(1) or ""
    text = text.strip()
    sm = re.fullmatch(r"\\shortstack\{(.*)\}", text, flags=re.S)
    if sm:
        text = sm.group(1).strip()
    if text in MARKERS:
        return "marker", MARKERS[text], align
    return "text", text, align


_CMD = re.compile(
    r"\\(thinlines|thicklines|Thicklines|path|drawline|dashline|put|multiput)(?![A-Za-z])"
)


def parse_picture(body: str) -> list[Element]:
    """The drawing commands of a picture body, in order, with the line state in force."""
    out: list[Element] = []
    weight = "thin"
    i = 0
    while True:
        m = _CMD.search(body, i)
        if not m:
            return out
        cmd, i = m.group(1), m.end()
        if cmd in ("thinlines", "thicklines", "Thicklines"):
            weight = {"thinlines": "thin", "thicklines": "thick", "Thicklines": "Thick"}[cmd]
            continue
        if cmd in ("path", "drawline", "dashline"):
            dash = "solid"
            opt = re.match(r"\s*(\{[^}]*\})?\s*(\[[^\]]*\])?", body[i:])
            if cmd != "path":
                dash = cmd + (opt.group(1) or "") + (opt.group(2) or "")
            i += opt.end()
            pts, i = read_pairs(body, i)
            if pts:
                out.append(Element("path", len(out), weight, dash, pts))
            continue
        # \put(x,y){...} and \multiput(x,y)(dx,dy){n}{...}
        pts, i = read_pairs(body, i)
        positions = [pts[0]]
        if cmd == "multiput":
            n_str, i = balanced(body, body.index("{", i))
            (x0, y0), (dx, dy) = pts[0], pts[1]
            positions = [(x0 + k * dx, y0 + k * dy) for k in range(int(n_str))]
        i = body.index("{", i)
        content, i = balanced(body, i)
        kind, text, align = classify_box(content)
        if kind == "other":
            continue
        for p in positions:
            out.append(Element(kind, len(out), weight, "solid", [p], text, align))


@dataclass
class FigureSource:
    label: str
    number: int  #: figure number in LaTeX order (printed copies only)
    caption: str
    body: str  #: the figure environment's text
    duplicate: str  #: "none", "identical" or "differs" (the end-matter copy)
    other: str = ""  #: the end-matter copy's text, if any


def find_figures(tex: str) -> list[FigureSource]:
    """Figure environments by label, first occurrence; numbered in order of appearance.

    The paper prints each figure once in the text (the ``\\ifx\\grdraft\\undefined\\else``
    branch, taken since ``\\grdraft`` is defined) and once more in an end-matter block for the
    unset-draft case; the second copies are only compared with the first.
    """
    tex = strip_comments(tex)
    envs = re.findall(r"\\begin\{figure\}.*?\\end\{figure\}", tex, flags=re.S)
    figs: dict[str, FigureSource] = {}
    for env in envs:
        lab = re.search(r"\\label\{([^}]*)\}", env)
        label = lab.group(1) if lab else f"unlabelled{len(figs)}"
        cap = ""
        mc = re.search(r"\\caption\{", env)
        if mc:
            cap, _ = balanced(env, mc.end() - 1)
        if label in figs:
            first = figs[label]
            same = _picture_of(first.body) == _picture_of(env)
            first.duplicate = "identical" if same else "differs"
            first.other = env
            continue
        figs[label] = FigureSource(label, len(figs) + 1, " ".join(cap.split()), env, "none")
    return list(figs.values())


def _picture_of(env: str) -> str:
    m = re.search(r"\\begin\{picture\}.*?\\end\{picture\}", env, flags=re.S)
    return " ".join(m.group(0).split()) if m else ""


# --------------------------------------------------------------------------------------------
# Axes
# --------------------------------------------------------------------------------------------
def parse_number(text: str) -> float | None:
    """A tick label's value: '0.5', '-2', '1e-3', '$10^{-2}$', '$10^3$' (None otherwise)."""
    t = text.strip().strip("$").replace(" ", "")
    m = re.fullmatch(r"10\^\{?([-+]?\d+)\}?", t)
    if m:
        return 10.0 ** int(m.group(1))
    m = re.fullmatch(r"(" + _NUM + r")(?:\\times10\^\{?([-+]?\d+)\}?)?", t)
    if m:
        return float(m.group(1)) * (10.0 ** int(m.group(2)) if m.group(2) else 1.0)
    return None


@dataclass
class Axis:
    """Linear (or log10) map from picture units to data units, fitted on the labelled ticks."""

    name: str
    log: bool
    slope: float
    intercept: float
    ticks: list[tuple[float, float]]  #: (picture coordinate, label value)
    residual_rms: float  #: RMS of (fitted - label) over the ticks [data units]
    residual_max: float  #: largest |fitted - label| [data units]
    residual_pic: float  #: largest |tick - inverse(label)| [picture units]

    def __call__(self, p):
        v = self.intercept + self.slope * np.asarray(p, dtype=float)
        return 10.0**v if self.log else v

    def step(self) -> float:
        """Data size of one picture unit (the digitisation resolution), near the axis origin."""
        return abs(self.slope) if not self.log else float("nan")


def fit_axis(name: str, ticks: list[tuple[float, float]]) -> Axis:
    """Least-squares map value = a + b * coordinate (log10(value) if the labels are decades)."""
    if len(ticks) < 2:
        raise ValueError(f"axis {name}: fewer than two labelled ticks")
    pic = np.array([t[0] for t in ticks])
    val = np.array([t[1] for t in ticks])
    log = bool(np.all(val > 0)) and _is_log(val)
    target = np.log10(val) if log else val
    b, a = np.polyfit(pic, target, 1)
    fitted = a + b * pic
    res = (10.0**fitted - val) if log else (fitted - val)
    res_pic = (target - a) / b - pic
    return Axis(
        name,
        log,
        float(b),
        float(a),
        ticks,
        float(np.sqrt(np.mean(res**2))),
        float(np.max(np.abs(res))),
        float(np.max(np.abs(res_pic))),
    )


def _is_log(val: np.ndarray) -> bool:
    """Labels that are successive decades (1, 10, 100 ... or 1e-3, 1e-2 ...)."""
    lv = np.log10(val)
    return len(val) >= 3 and np.allclose(lv, np.round(lv)) and len(set(np.round(lv))) == len(lv)


@dataclass
class Frame:
    x0: float
    x1: float
    y0: float
    y1: float


def find_frame(elems: list[Element]) -> Frame | None:
    """The plot frame: the largest closed axis-aligned 5-point path."""
    best, area = None, 0.0
    for e in elems:
        p = e.points
        if e.kind != "path" or len(p) != 5 or p[0] != p[-1]:
            continue
        xs, ys = {q[0] for q in p}, {q[1] for q in p}
        if len(xs) == 2 and len(ys) == 2:
            a = (max(xs) - min(xs)) * (max(ys) - min(ys))
            if a > area:
                best, area = Frame(min(xs), max(xs), min(ys), max(ys)), a
    return best


def is_tick(e: Element, fr: Frame) -> str | None:
    """'x' or 'y' if e is a tick mark (a short path pointing inward from the frame)."""
    if e.kind != "path" or len(e.points) != 2 or e.dash != "solid":
        return None
    (xa, ya), (xb, yb) = e.points
    if ya == yb and 0 < abs(xb - xa) <= TICK_MAX_LEN and fr.y0 <= ya <= fr.y1:
        if (xa == fr.x0 and xb > xa) or (xa == fr.x1 and xb < xa):
            return "y"
    if xa == xb and 0 < abs(yb - ya) <= TICK_MAX_LEN and fr.x0 <= xa <= fr.x1:
        if (ya == fr.y0 and yb > ya) or (ya == fr.y1 and yb < ya):
            return "x"
    return None


# --------------------------------------------------------------------------------------------
# Series
# --------------------------------------------------------------------------------------------
@dataclass
class Point:
    x: float
    y: float
    lo: float | None = None  #: error bar ends [picture units]
    hi: float | None = None


@dataclass
class Series:
    name: str
    weight: str
    dash: str
    marker: str  #: marker name, or "" for a line without markers
    points: list[Point]
    line: bool  #: drawn with a connecting line


@dataclass
class Extracted:
    fig: FigureSource
    meta: dict
    frame: Frame
    xaxis: Axis
    yaxis: Axis
    xlabel: str
    ylabel: str
    series: list[Series]
    notes: list[str]


def _inside(p, fr: Frame, pad: float = 0.0) -> bool:
    return fr.x0 - pad <= p[0] <= fr.x1 + pad and fr.y0 - pad <= p[1] <= fr.y1 + pad


def _error_bars(paths: list[Element]) -> tuple[list[tuple[float, float, float]], set[int]]:
    """Error bars (x, lo, hi): a vertical 2-point path with a horizontal cap at each end."""
    bars, used = [], set()
    two = [e for e in paths if len(e.points) == 2 and e.dash == "solid"]
    horiz = {}
    for e in two:
        (xa, ya), (xb, yb) = e.points
        if ya == yb and xa != xb:
            horiz.setdefault(((xa + xb) / 2, ya), []).append(e)
    for e in two:
        (xa, ya), (xb, yb) = e.points
        if xa != xb or ya == yb:
            continue
        lo, hi = min(ya, yb), max(ya, yb)
        caps = horiz.get((xa, lo)), horiz.get((xa, hi))
        if caps[0] and caps[1]:
            c0 = next((c for c in caps[0] if c.index not in used), None)
            c1 = next((c for c in caps[1] if c.index not in used and c is not c0), None)
            if c0 is not None and c1 is not None:
                bars.append((xa, lo, hi))
                used.update({e.index, c0.index, c1.index})
    return bars, used


def _polylines(paths: list[Element]) -> list[Element]:
    """Join consecutive path pieces (end of one = start of next, same style); dedupe points."""
    lines: list[Element] = []
    for e in paths:
        last = lines[-1] if lines else None
        if (
            last is not None
            and last.weight == e.weight
            and last.dash == e.dash
            and last.points[-1] == e.points[0]
            and last.index == e.index - 1
        ):
            last.points = last.points + e.points[1:]
            last.index = e.index
        else:
            lines.append(Element("path", e.index, e.weight, e.dash, list(e.points)))
    for ln in lines:
        pts = [ln.points[0]]
        for q in ln.points[1:]:
            if q != pts[-1]:
                pts.append(q)
        ln.points = pts
    return lines


def extract_figure(fig: FigureSource) -> Extracted | str:
    """The calibrated series of one figure, or a sentence saying why there are none."""
    meta = FIGURES.get(fig.label, {})
    mp = re.search(r"\\begin\{picture\}(.*?)\\end\{picture\}", fig.body, flags=re.S)
    if not mp:
        why = []
        for where, body in (("printed copy", fig.body), ("end-matter copy", fig.other)):
            mi = re.search(r"\\input\s+([\w.\-/]+)", body)
            files = re.findall(r"\\psfig\{file=\s*([^,}]*)", body)
            if mi:
                why.append(
                    f"{where}: '\\input {mi.group(1)}', a file not included with the paper's source"
                )
            elif files and not any(f.strip() for f in files):
                why.append(f"{where}: \\psfig with an empty file name")
            elif files:
                names = ", ".join(f.strip() for f in files)
                why.append(f"{where}: EPS images ({names}), not included and not plot data")
        return "; ".join(why) + ": no data" if why else "no picture environment: no data"
    elems = parse_picture(mp.group(1))
    fr = find_frame(elems)
    if fr is None:
        return "a schematic picture (no plot frame, no tick labels): not a data figure"

    notes: list[str] = []
    used: set[int] = set()
    for e in elems:
        if e.kind == "path" and len(e.points) == 5 and e.points[0] == e.points[-1]:
            if find_frame([e]) == fr:
                used.add(e.index)
    # Tick candidates; a candidate is a tick only if it is mirrored on the opposite edge or
    # sits at a numeric label (an error bar ending on the frame is neither).
    cand = {"x": {}, "y": {}}
    for e in elems:
        ax = is_tick(e, fr)
        if ax and e.index not in used:
            (xa, ya) = e.points[0]
            pos, edge = (xa, ya) if ax == "x" else (ya, xa)
            cand[ax].setdefault(pos, []).append((edge, e))
    label_pos = {"x": [], "y": []}
    for e in elems:
        if e.kind == "text" and parse_number(e.text) is not None:
            if e.xy[1] < fr.y0:
                label_pos["x"].append(e.xy[0])
            if e.xy[0] < fr.x0:
                label_pos["y"].append(e.xy[1])
    ticks = {"x": [], "y": []}
    for ax in ("x", "y"):
        for pos, lst in cand[ax].items():
            mirrored = len({edge for edge, _ in lst}) == 2
            at_label = any(abs(pos - q) <= LABEL_TOL for q in label_pos[ax])
            if mirrored or at_label:
                ticks[ax].append(pos)
                used.update(e.index for _, e in lst)

    labelled = {"x": [], "y": []}
    xlabel = ylabel = ""
    for e in elems:
        if e.kind != "text":
            continue
        x, y = e.xy
        val = parse_number(e.text)
        if val is not None and y < fr.y0:
            near = [t for t in ticks["x"] if abs(t - x) <= LABEL_TOL]
            if near:
                labelled["x"].append((min(near, key=lambda t: abs(t - x)), val))
                used.add(e.index)
                continue
        if val is not None and x < fr.x0:
            near = [t for t in ticks["y"] if abs(t - y) <= LABEL_TOL]
            if near:
                labelled["y"].append((min(near, key=lambda t: abs(t - y)), val))
                used.add(e.index)
                continue
        if not _inside(e.xy, fr):
            if y < fr.y0:
                xlabel = e.text
            elif x < fr.x0:
                ylabel = e.text
            used.add(e.index)
    xaxis = fit_axis("x", sorted(set(labelled["x"])))
    yaxis = fit_axis("y", sorted(set(labelled["y"])))

    # Legend entries: a text inside the frame immediately followed by a horizontal sample line.
    rest = [e for e in elems if e.index not in used]
    legends = []  # (position in rest, name, sample Element)
    for k, e in enumerate(rest[:-1]):
        nxt = rest[k + 1]
        if e.kind == "text" and nxt.kind == "path" and len(nxt.points) == 2:
            (xa, ya), (xb, yb) = nxt.points
            if ya == yb == e.xy[1] and 0 < xa - e.xy[0] <= 40 and xb > xa:
                legends.append((k, clean_tex(e.text), nxt))
    for e in rest:
        if e.kind == "text" and not any(e is rest[k] for k, _, _ in legends):
            notes.append(f"unused text {e.text!r} at {e.xy}")

    groups = []  # (legend name or None, sample or None, elements)
    starts = [k for k, _, _ in legends] + [len(rest)]
    if starts[0] > 0:
        groups.append((None, None, rest[: starts[0]]))
    for (k, name, sample), end in zip(legends, starts[1:], strict=True):
        groups.append((name, sample, [e for e in rest[k + 1 : end] if e is not sample]))

    series: list[Series] = []
    unlabelled = list(meta.get("unlabelled", []))
    for name, sample, group in groups:
        if sample is not None:
            (sx0, sy), (sx1, _) = sample.points

            def in_key(e, sx0=sx0, sx1=sx1, sy=sy):
                return all(sx0 <= p[0] <= sx1 and abs(p[1] - sy) <= 10 for p in e.points)

            group = [e for e in group if not in_key(e)]
        paths = [e for e in group if e.kind == "path"]
        bars, bar_idx = _error_bars(paths)
        lines = _polylines([e for e in paths if e.index not in bar_idx])
        markers, seen = [], set()
        for e in group:
            if e.kind == "marker":
                key = (e.xy, e.text)
                if key in seen:
                    continue
                seen.add(key)
                markers.append(e)
        sstyle = None
        if sample is not None:
            sstyle = (sample.weight, sample.dash)
        elif markers:
            sstyle = (markers[0].weight, "solid")
        main = [ln for ln in lines if sstyle is None or (ln.weight, ln.dash) == sstyle]
        extra = [ln for ln in lines if ln not in main]
        if sample is None:  # no legend entry: every line is its own unlabelled series
            main, extra = [], lines
            name = unlabelled.pop(0) if (markers and unlabelled) else "unlabelled markers"
        msym = markers[0].text if markers else ""
        if len({m.text for m in markers}) > 1:
            notes.append(
                f"legend {name!r}: several marker symbols {sorted({m.text for m in markers})}"
            )

        built: list[Series] = []
        if main or markers:
            if not main:  # markers (and error bars) only
                built.append(
                    Series(name, sstyle[0], sstyle[1], msym, [Point(*m.xy) for m in markers], False)
                )
            else:
                left = list(markers)
                for ln in main:
                    if markers:
                        at = {m.xy: m for m in left}
                        on = [at[p] for p in ln.points if p in at]
                        left = [m for m in left if m not in on]
                        pts = [Point(*m.xy) for m in on]
                    else:
                        pts = [Point(*p) for p in ln.points]
                    built.append(Series(name, ln.weight, ln.dash, msym, pts, True))
                if left:
                    notes.append(f"legend {name!r}: {len(left)} markers on no line")
                    built.append(
                        Series(
                            name + " (off-line)",
                            sstyle[0],
                            sstyle[1],
                            msym,
                            [Point(*m.xy) for m in left],
                            False,
                        )
                    )
            if len(main) > 1:
                order = sorted(
                    range(len(main)), key=lambda j: np.mean([p.y for p in built[j].points])
                )
                subs = meta.get("multi") or [f"#{j + 1}" for j in range(len(main))]
                if len(subs) != len(main):
                    raise ValueError(f"{fig.label}: {len(main)} lines for legend {name!r}")
                for rank, j in enumerate(order):
                    built[j].name = f"{name}, {subs[rank]}"
                built = [built[j] for j in order] + built[len(main) :]
        # attach error bars to the nearest point with the same x inside the bar
        pts_all = [p for s in built for p in s.points]
        for x, lo, hi in bars:
            cand = [p for p in pts_all if abs(p.x - x) <= 1 and lo - 1 <= p.y <= hi + 1]
            if not cand:
                notes.append(f"legend {name!r}: error bar at x={x} ({lo}..{hi}) without a point")
                continue
            p = min(cand, key=lambda p: abs(p.y - (lo + hi) / 2))
            if p.lo is not None:
                notes.append(f"legend {name!r}: two error bars on the point {p.x, p.y}")
            p.lo, p.hi = lo, hi
        series.extend(built)
        for ln in extra:
            nm = unlabelled.pop(0) if unlabelled else f"unlabelled {ln.weight} {ln.dash} line"
            series.append(Series(nm, ln.weight, ln.dash, "", [Point(*p) for p in ln.points], True))
    for s in series:
        if not s.line:
            s.points.sort(key=lambda p: (p.x, p.y))
    return Extracted(fig, meta, fr, xaxis, yaxis, xlabel, ylabel, series, notes)


# --------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------
def table(ex: Extracted) -> tuple[list[str], list[list]]:
    """Column names and rows of a figure's CSV, in physical units."""
    xname, xfac, _ = ex.meta.get("x", ("x", 1.0, ""))
    yname, yfac, _ = ex.meta.get("y", ("y", 1.0, ""))
    has_err = any(p.lo is not None for s in ex.series for p in s.points)
    cols = ["series", xname, yname] + ([f"{yname}_err", f"{yname}_lo", f"{yname}_hi"] * has_err)
    rows = []
    for s in ex.series:
        for p in s.points:
            x = float(ex.xaxis(p.x)) * xfac
            y = float(ex.yaxis(p.y)) * yfac
            row = [s.name, _fmt(x), _fmt(y)]
            if has_err:
                if p.lo is None:
                    row += ["", "", ""]
                else:
                    lo, hi = (float(ex.yaxis(v)) * yfac for v in (p.lo, p.hi))
                    row += [_fmt(max(hi - y, y - lo)), _fmt(lo), _fmt(hi)]
            rows.append(row)
    return cols, rows


def _fmt(v: float) -> str:
    return f"{v:.6g}" if abs(v) >= 1e-12 else "0"


def csv_text(cols, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    w.writerows(rows)
    return buf.getvalue()


MANIFEST_COLS = [
    "label",
    "latex_figure",
    "file",
    "status",
    "n_series",
    "n_points",
    "x_ticks",
    "x_residual_rms",
    "x_residual_max",
    "x_residual_pic",
    "x_per_unit",
    "y_ticks",
    "y_residual_rms",
    "y_residual_max",
    "y_residual_pic",
    "y_per_unit",
]


def manifest_rows(figs, results) -> list[list]:
    rows = []
    for fig in figs:
        r = results[fig.label]
        if isinstance(r, str):
            rows.append([fig.label, fig.number, "", r] + [""] * (len(MANIFEST_COLS) - 4))
            continue
        xf = r.meta["x"][1]
        yf = r.meta["y"][1]
        rows.append(
            [
                fig.label,
                fig.number,
                r.meta["slug"] + ".csv",
                "extracted",
                len(r.series),
                sum(len(s.points) for s in r.series),
                len(r.xaxis.ticks),
                _fmt(r.xaxis.residual_rms * xf),
                _fmt(r.xaxis.residual_max * xf),
                _fmt(r.xaxis.residual_pic),
                _fmt(r.xaxis.step() * xf),
                len(r.yaxis.ticks),
                _fmt(r.yaxis.residual_rms * yf),
                _fmt(r.yaxis.residual_max * yf),
                _fmt(r.yaxis.residual_pic),
                _fmt(r.yaxis.step() * yf),
            ]
        )
    return rows


README_HEAD = """\
# Data of the paper's figures, extracted from its LaTeX picture code

Dury & Ristow (1998), `../shared/paper/dury_ristow_1998.tex`: its plots are gnuplot `eepic`
pictures, so every point is an exact picture coordinate. `extract.py` calibrates each plot's axes
on its labelled tick marks (least squares, linear; log if the labels were decades - none are),
splits the drawing into legend groups, recognises polylines, point markers and error bars, and
writes the tables below in physical units. This file is generated by it - edit `extract.py`.

    python3 reproduction/paper_data/extract.py             # rewrite the CSVs and this README
    python3 reproduction/paper_data/extract.py --check     # compare with the committed files
    python3 reproduction/paper_data/extract.py --plot /tmp/paper_png   # redraw them (PNG)

Figure numbers are LaTeX's (order of the printed captions: the schematic cross-section is
Fig. 1, so the q(t) time series is Fig. 3; other notes in this repository count differently,
e.g. `python/tumbler/analysis/plots.py` calls it Fig. 4 - the `\\label` names are unambiguous,
and manifest.csv maps them to the numbers). Each figure also appears a second time in the
end-matter block (for the undefined-draft case); the copies were compared with the printed ones.

Every CSV has the columns `series`, x, y (unit-bearing names) and, where the figure has error
bars, `<y>_err` (the larger half-length of the bar: two bars are clipped by the frame) and
`<y>_lo`, `<y>_hi` (the bar's ends). Points of a marker series are its markers (duplicates
dropped); points of a line without markers are the line's vertices. Digitisation resolution is
one picture unit (column "per unit" below); coordinates are integers, so the data are exact to
+-0.5 unit. The calibration residual is that of the fitted axis map on the tick labels.
`manifest.csv` holds the same per-figure facts in machine-readable form.
"""


def readme_text(figs, results) -> str:
    out = [README_HEAD]
    out.append("## Files\n")
    for fig in figs:
        r = results[fig.label]
        if isinstance(r, str):
            continue
        m = r.meta
        cols, rows = table(r)
        out.append(f"### `{m['slug']}.csv` - Fig. {fig.number} (`\\label{{{fig.label}}}`)\n")
        out.append(f'{m["title"]}. Caption: "{fig.caption}"\n')
        out.append(f"- x `{cols[1]}`: {m['x'][2]}; y `{cols[2]}`: {m['y'][2]}.")
        for ax, fac in ((r.xaxis, m["x"][1]), (r.yaxis, m["y"][1])):
            out.append(
                f"- {ax.name} axis: {len(ax.ticks)} labelled ticks "
                f"({', '.join(f'{v:g}' for _, v in ax.ticks)}), {'log' if ax.log else 'linear'}; "
                f"residual rms {ax.residual_rms * fac:.3g}, max {ax.residual_max * fac:.3g} "
                f"[data units] = {ax.residual_pic:.2f} picture units; "
                f"1 picture unit = {ax.step() * fac:.4g}."
            )
        out.append(f"- duplicate copy in the end matter: {fig.duplicate}.")
        out.append("- series:")
        for s in r.series:
            style = f"{s.weight} {'line' if s.line else 'no line'}"
            style += f", {s.dash}" if s.dash != "solid" else ""
            style += f", marker {s.marker}" if s.marker else ""
            nerr = sum(p.lo is not None for p in s.points)
            xs = [float(r.xaxis(p.x)) * m["x"][1] for p in s.points]
            out.append(
                f"  - `{s.name}`: {len(s.points)} points ({style}"
                f"{f', {nerr} error bars' if nerr else ''}), "
                f"x {min(xs):.4g} .. {max(xs):.4g}"
            )
        for c in m.get("caveats", []):
            out.append(f"- caveat: {c}")
        for n in r.notes:
            out.append(f"- parser note: {n}")
        out.append("")
    out.append("## Checks against the paper's text\n")
    out.append("Asserted by `tests/test_paper_data.py` on the committed tables.\n")
    out.append("| quantity | the text says | the extracted data give |")
    out.append("|---|---|---|")
    for q, txt, got in text_checks(results):
        out.append(f"| {q} | {txt} | {got} |")
    out.append("")
    out.append("## Figures with no extractable data\n")
    for fig in figs:
        r = results[fig.label]
        if isinstance(r, str):
            out.append(f'- Fig. {fig.number} (`{fig.label}`, "{fig.caption}"): {r}.')
    out.append(
        "\nThe missing `fourier.tex`, `centroid.tex` and `center.tex` mean that the spectrum's"
        " peaks (T = 2.56 s, 3.18 s), the centroid fits (T = 2.48 s, t_c = 20.7 s / 20.1 s,"
        " stretched t_c = 14.0 s, beta = 0.88) and the centroid distance (0.22 cm) cannot be"
        " checked against figure data; the tests check the recirculation period on the q(t)"
        " fluctuations of Fig. 3 instead.\n"
    )
    return "\n".join(out)


def _series_xy(ex: Extracted) -> dict[str, dict[str, np.ndarray]]:
    """series name -> column -> values, in the CSV's physical units."""
    cols, rows = table(ex)
    out: dict[str, dict[str, list]] = {}
    for r in rows:
        d = out.setdefault(r[0], {})
        for c, v in zip(cols[1:], r[1:], strict=True):
            d.setdefault(c, []).append(float(v) if v != "" else math.nan)
    return {k: {c: np.array(v) for c, v in d.items()} for k, d in out.items()}


def _sat_fit(t, q, t0s, tcs):
    """Grid least squares of q = a (1 - exp(-(t - t0)/tc)): (a, tc, t0, rms)."""
    t0g, tcg = np.meshgrid(np.asarray(t0s, float), np.asarray(tcs, float), indexing="ij")
    b = 1 - np.exp(-(t[None, None, :] - t0g[..., None]) / tcg[..., None])
    a = (b @ q) / np.einsum("ijk,ijk->ij", b, b)
    rss = np.sum((q - a[..., None] * b) ** 2, axis=-1)
    i, j = np.unravel_index(np.argmin(rss), rss.shape)
    return a[i, j], tcg[i, j], t0g[i, j], math.sqrt(rss[i, j] / len(t))


def _main_period(t, r, periods):
    """Period of the largest least-squares sinusoid in r(t) (uneven sampling allowed)."""
    power = []
    for T in periods:
        w = 2 * math.pi / T
        A = np.c_[np.cos(w * t), np.sin(w * t), np.ones_like(t)]
        c = np.linalg.lstsq(A, r, rcond=None)[0]
        power.append(c[0] ** 2 + c[1] ** 2)
    return periods[int(np.argmax(power))]


def text_checks(results) -> list[tuple[str, str, str]]:
    """(quantity, the paper's text, the extracted data) for the README; the same checks are
    asserted by tests/test_paper_data.py on the committed CSVs."""
    out = []
    g = {lab: _series_xy(r) for lab, r in results.items() if not isinstance(r, str)}
    if "density" in g:
        d = g["density"]
        tot = d["total"]
        mean = tot["eta"][tot["r_cm"] > 1].mean()
        gap = np.abs(d["small"]["eta"] + d["large"]["eta"] - tot["eta"]).max()
        out.append(
            (
                "Fig. 2: total packing fraction",
                "eta = 0.64 in each shell",
                f"{tot['eta'].min():.3f}..{tot['eta'].max():.3f}, mean {mean:.3f} for "
                f"r > 1 cm; small + large - total <= {gap:.4f}",
            )
        )
    if "q_time_series" in g:
        d = g["q_time_series"]
        f = d["fit"]
        a, tc, t0, rms = _sat_fit(
            f["t_s"], f["q"], np.linspace(1.6, 2.1, 26), np.linspace(4.5, 6.5, 101)
        )
        out.append(
            (
                "Fig. 3: the drawn fit curve",
                "q_inf = 0.644 +- 0.040, t_c = 6.1 +- 0.3 s",
                f"q_inf (1 - exp(-(t - t0)/t_c)): q_inf = {a:.3f}, t_c = {tc:.2f} s, "
                f"t0 = {t0:.2f} s (rms {rms:.4f}); differs from the text",
            )
        )
        q50 = d["50% filled"]
        a, tc, _, _ = _sat_fit(q50["t_s"], q50["q"], [0.0], np.linspace(3, 15, 1201))
        out.append(
            (
                "Fig. 3: fit of the 50 % data (t0 = 0)",
                "q_inf = 0.644, t_c = 6.1 s",
                f"q_inf = {a:.3f}, t_c = {tc:.2f} s",
            )
        )
        for s, txt in (("50% filled", "2.56 +- 0.09 s"), ("80% filled", "3.18 +- 0.15 s")):
            t, q = d[s]["t_s"], d[s]["q"]
            a, tc, _, _ = _sat_fit(t, q, [0.0], np.linspace(2, 30, 561))
            T = _main_period(t, q - a * (1 - np.exp(-t / tc)), np.linspace(1.2, 8, 681))
            out.append(
                (
                    f"Fig. 3 ({s}): main period of q - fit (Fig. 4 is missing)",
                    f"T = {txt}",
                    f"T = {T:.2f} s",
                )
            )
    if "q_max" in g:
        d = g["q_max"]
        best = ", ".join(f"{s} {v['f_percent'][np.argmax(v['q_inf'])]:.1f} %" for s, v in d.items())
        out.append(("Fig. 5: filling of best segregation", "~60 % (more than half-filled)", best))
        one = d["1.0mm"]
        k = int(np.argmin(abs(one["f_percent"] - 50)))
        out.append(
            (
                "Fig. 5: q_inf, 1.0 mm, f = 50 %",
                "0.644 +- 0.040",
                f"{one['q_inf'][k]:.3f} +- {one['q_inf_err'][k]:.3f} at "
                f"f = {one['f_percent'][k]:.1f} %",
            )
        )
    if "q_time" in g:
        one = g["q_time"]["1.0mm"]
        k = int(np.argmin(abs(one["f_percent"] - 50)))
        out.append(
            (
                "Fig. 6: n_c, 1.0 mm, f = 50 %",
                "Omega t_c/(2 pi) = 1.525 +- 0.075",
                f"{one['n_c'][k]:.3f} +- {one['n_c_err'][k]:.3f}",
            )
        )
    if "critical" in g:
        d = g["critical"]
        sl, ic = np.polyfit(d["fit"]["Phi"], d["fit"]["q_inf"], 1)
        s2, i2 = np.polyfit(d["data"]["Phi"], d["data"]["q_inf"], 1)
        out.append(
            (
                "Fig. 7: the drawn fit line",
                "c = 1.6 +- 0.1, Phi_0 = 1.00 +- 0.02",
                f"c = {-sl:.3f}, Phi_0 = {-ic / sl:.4f}; unweighted fit of the 7 points: "
                f"c = {-s2:.3f}, Phi_0 = {-i2 / s2:.4f}",
            )
        )
        out.append(
            (
                "Fig. 7: the vertical dashed line",
                "Phi_T = (2 - sqrt 3)/sqrt 3 = 0.1547",
                f"Phi = {d['Phi_T']['Phi'][0]:.4f}",
            )
        )
    if "theta_rolling" in g:
        d = g["theta_rolling"]
        allv = np.concatenate([v["theta_deg"] for v in d.values()])
        a, b = d["R=1.0mm, mu=0.2"]["theta_deg"][1], d["R=1.5mm, mu=0.2"]["theta_deg"][1]
        out.append(
            (
                "Fig. 12: range of the angle of repose",
                "20-36 degrees",
                f"{allv.min():.2f}..{allv.max():.2f} degrees",
            )
        )
        out.append(
            (
                "Fig. 12: mu = 0.2, r0 = 0.025 mm",
                "same angle for both sizes (~29 deg)",
                f"R = 1.0 mm {a:.2f}, R = 1.5 mm {b:.2f} degrees",
            )
        )
    return out


def plot(ex: Extracted, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = ex.meta
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for s in ex.series:
        x = np.array([float(ex.xaxis(p.x)) * m["x"][1] for p in s.points])
        y = np.array([float(ex.yaxis(p.y)) * m["y"][1] for p in s.points])
        ls = "--" if s.dash != "solid" else "-"
        kw = dict(lw=MPL_WIDTH[s.weight], ls=ls if s.line else "none", color="k")
        if s.marker:
            kw.update(marker=MPL_MARKER[s.marker], ms=5, mfc="none")
        ax.plot(x, y, label=s.name, **kw)
        err = [(xi, p) for xi, p in zip(x, s.points, strict=True) if p.lo is not None]
        for xi, p in err:
            lo, hi = (float(ex.yaxis(v)) * m["y"][1] for v in (p.lo, p.hi))
            ax.plot([xi, xi], [lo, hi], color="k", lw=MPL_WIDTH[s.weight])
    for label, func in m.get("overlays", []):
        x = np.linspace(float(ex.xaxis(ex.frame.x0)), float(ex.xaxis(ex.frame.x1)), 400)
        ax.plot(x * m["x"][1], func(x), ":", color="tab:red", lw=1.2, label=label)
    fr = ex.frame
    ax.set_xticks([v * m["x"][1] for _, v in ex.xaxis.ticks])
    ax.set_yticks([v * m["y"][1] for _, v in ex.yaxis.ticks])
    for axis, lim, (x0, x1), fac in (
        (ex.xaxis, ax.set_xlim, (fr.x0, fr.x1), m["x"][1]),
        (ex.yaxis, ax.set_ylim, (fr.y0, fr.y1), m["y"][1]),
    ):
        vals = [v for _, v in axis.ticks] + [float(axis(x0)), float(axis(x1))]
        lim(min(vals) * fac, max(vals) * fac)
    ax.set_xlabel(m["x"][0])
    ax.set_ylabel(m["y"][0])
    ax.set_title(f"Fig. {ex.fig.number} ({ex.fig.label}) - extracted", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def extract_all(tex_path: Path):
    figs = find_figures(tex_path.read_text(encoding="latin-1"))
    results = {f.label: extract_figure(f) for f in figs}
    return figs, results


def outputs(figs, results) -> dict[str, str]:
    """File name -> text of everything the script writes."""
    files = {}
    for fig in figs:
        r = results[fig.label]
        if not isinstance(r, str):
            files[r.meta["slug"] + ".csv"] = csv_text(*table(r))
    files["manifest.csv"] = csv_text(MANIFEST_COLS, manifest_rows(figs, results))
    files["README.md"] = readme_text(figs, results)
    return files


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tex", nargs="?", type=Path, default=DEFAULT_TEX, help="the paper's .tex")
    ap.add_argument("--out", type=Path, default=HERE, help="output folder (default: here)")
    ap.add_argument("--plot", type=Path, metavar="DIR", help="also draw each figure to DIR/*.png")
    ap.add_argument("--check", action="store_true", help="compare with --out, write nothing")
    args = ap.parse_args(argv)

    figs, results = extract_all(args.tex.resolve())
    files = outputs(figs, results)
    for fig in figs:
        r = results[fig.label]
        if isinstance(r, str):
            print(f"Fig. {fig.number:2d} {fig.label:15s} -- {r}")
            continue
        print(
            f"Fig. {fig.number:2d} {fig.label:15s} -> {r.meta['slug']}.csv: "
            f"{len(r.series)} series, {sum(len(s.points) for s in r.series)} points; "
            f"residual x {r.xaxis.residual_pic:.2f}, y {r.yaxis.residual_pic:.2f} picture units"
        )
        for n in r.notes:
            print(f"      note: {n}")
    if args.check:
        bad = [
            n
            for n, t in files.items()
            if not (args.out / n).is_file() or (args.out / n).read_text() != t
        ]
        print("up to date" if not bad else f"differ: {', '.join(bad)}")
        return 1 if bad else 0
    args.out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (args.out / name).write_text(text)
    if args.plot:
        args.plot.mkdir(parents=True, exist_ok=True)
        for fig in figs:
            r = results[fig.label]
            if not isinstance(r, str):
                plot(r, args.plot / f"{r.meta['slug']}.png")
        print(f"figures drawn to {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
