"""report.html, opened in a real headless browser (Debian's chromium, WebGL in software).

The inputs are built once, as ``hdgear build`` builds them, for a coarse design (module 1,
60/62 teeth): solve, check, solids and files (STEP/STL/GLB …), figures, report data, design
copy; then :func:`write_html_report`. The page is read back three ways: as text (no URL, no
Python literal, no negative zero, a unit on every number, every figure and the GLB embedded
byte for byte), through ``chromium --dump-dom`` (the viewer's status and triangle count, the
page's own record of script errors and blocked requests, and chromium's console log), and as
a ``--screenshot`` whose 3D canvas must show the parts in their colours.

chromium is needed: missing, these tests fail under CI (``CI`` set; ``.ci/run`` installs
it) and are skipped with the reason elsewhere (``apt-get install chromium``).
"""

from __future__ import annotations

import base64
import html
import json
import os
import re
import shutil
import struct
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from hdgear.design import default_design
from hdgear.solution import solve
from conftest import COARSE

pytest.importorskip("OCP")

CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'"
WINDOW = (1200, 1400)                 # CSS px = screenshot px (device scale factor 1)
BACKGROUND = np.array([0.965, 0.969, 0.976])   # the viewer's clear colour


# ============================================================================ chromium
def _chromium() -> str | None:
    for name in (os.environ.get("HDGEAR_CHROMIUM"), "chromium", "chromium-browser"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@pytest.fixture(scope="module")
def browser():
    exe = _chromium()
    if exe is None:
        why = ("report.html is tested in a real browser and chromium is not installed "
               "(Debian: apt-get install -y chromium; or set HDGEAR_CHROMIUM)")
        if os.environ.get("CI"):
            pytest.fail(why + "; under CI it must be there: .ci/run installs it before make test", pytrace=False)
        pytest.skip(why)
    return exe


def run_chromium(exe: str, page: Path, work: Path, *extra: str, timeout: float = 240) -> subprocess.CompletedProcess:
    """One headless chromium run on ``page``: software WebGL, no network, a fresh profile."""
    profile = work / f"profile-{time.monotonic_ns()}"
    args = [exe, "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-extensions", "--disable-default-apps", "--no-first-run", "--disable-quic",
            f"--user-data-dir={profile}", "--host-resolver-rules=MAP * ~NOTFOUND",
            "--enable-logging=stderr", "--v=0", f"--window-size={WINDOW[0]},{WINDOW[1]}",
            "--hide-scrollbars", "--virtual-time-budget=5000", *extra, page.resolve().as_uri()]
    try:
        return subprocess.run(args, capture_output=True, text=True, timeout=timeout)
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def console_lines(stderr: str) -> list[str]:
    """The page's console messages as chromium logs them (``…:CONSOLE:…] "message", source: …``)."""
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


def viewer_attrs(dom: str) -> dict[str, str]:
    tag = re.search(r'<div id="hdgear-viewer"([^>]*)>', dom)
    assert tag, "no #hdgear-viewer in the dumped DOM"
    return dict(re.findall(r'([\w-]+)="([^"]*)"', tag.group(1)))


def body_errors(dom: str) -> int:
    m = re.search(r'<body[^>]*data-errors="(\d+)"', dom)
    assert m, "the page's error hook did not run (no data-errors on <body>)"
    return int(m.group(1))


# ============================================================================ GLB by hand
def glb_triangles(path: Path) -> int:
    """Triangles of every triangle primitive of every node in a GLB, read with struct and json."""
    raw = path.read_bytes()
    magic, version, _ = struct.unpack_from("<4sII", raw, 0)
    assert magic == b"glTF" and version == 2
    size, kind = struct.unpack_from("<II", raw, 12)
    assert kind == 0x4E4F534A
    gltf = json.loads(raw[20:20 + size])
    total = 0
    for node in gltf["nodes"]:
        if "mesh" not in node:
            continue
        for prim in gltf["meshes"][node["mesh"]]["primitives"]:
            if prim.get("mode", 4) != 4:
                continue
            acc = gltf["accessors"][prim["indices"] if "indices" in prim else prim["attributes"]["POSITION"]]
            total += acc["count"] // 3
    return total


def tiny_glb() -> bytes:
    """Three triangles exercising what trimesh's files do not: TRS and matrix nodes, an interleaved
    (strided) buffer view, uint8 indices and a primitive without indices; metres."""
    square = np.array([[0, 0, 0, 9, 9, 9], [1, 0, 0, 9, 9, 9], [1, 1, 0, 9, 9, 9], [0, 1, 0, 9, 9, 9]], "<f4")
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], "<f4")
    idx = np.array([0, 1, 2, 0, 2, 3, 0, 0], "<u1")          # 6 indices, padded to 8 bytes
    bin_ = square.tobytes() + tri.tobytes() + idx.tobytes()
    s = float(np.sqrt(0.5))
    gltf = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [2]}],
        "nodes": [
            {"name": "square", "mesh": 0, "translation": [1, 0, 0], "rotation": [0, 0, s, s], "scale": [2, 2, 2]},
            {"name": "triangle", "mesh": 1, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 3, 1]},
            {"name": "group", "children": [0, 1]},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 2, "material": 0}]},
                   {"primitives": [{"attributes": {"POSITION": 1}, "material": 1}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]}},
                      {"pbrMetallicRoughness": {"baseColorFactor": [0, 0, 1, 1]}}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 2, "componentType": 5121, "count": 6, "type": "SCALAR"},
        ],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 96, "byteStride": 24},
                        {"buffer": 0, "byteOffset": 96, "byteLength": 36},
                        {"buffer": 0, "byteOffset": 132, "byteLength": 6}],
        "buffers": [{"byteLength": len(bin_)}],
    }
    text = json.dumps(gltf).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(bin_), 0x004E4942) + bin_
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


# ============================================================================ the build
@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The coarse design built as ``hdgear build`` does, and its report.html."""
    from hdgear.analysis.check import run_check
    from hdgear.analysis.inspection import inspection_data, inspection_dict
    from hdgear.cad.export import export_all, placements
    from hdgear.errors import SolverError
    from hdgear.fileio import atomic_text
    from hdgear.mesh.formats import write_mesh_formats
    from hdgear.report.figures import write_figures
    from hdgear.report.html import write_html_report
    from hdgear.report.report import report_data

    design = default_design().with_changes(**COARSE)
    sol = solve(design)
    check = run_check(sol, angles=2, with_3d=False)
    out = tmp_path_factory.mktemp("html")
    files = dict(export_all(sol, out))
    where = placements(sol)             # the three parts (flexspline_deformed.stl has its own 3MF)
    stl = {k[:-len(".stl")]: p for k, p in files.items() if k.endswith(".stl") and k[:-len(".stl")] in where}
    files.update(write_mesh_formats(stl, where, out))
    figures = list(write_figures(sol, check, out))
    for p in figures:
        files[p.name] = p
    files["design.toml"] = atomic_text(out / "design.toml", design.to_toml(resolved=True))
    try:
        inspection = inspection_dict(inspection_data(sol))
    except SolverError:          # the coarse design's pins: measured where the solver allows
        inspection = None
    data = report_data(sol, check, files, figures)
    volumes = json.loads((out / "cad_report.json").read_text(encoding="utf-8"))
    t0 = time.perf_counter()
    page = write_html_report(out, data, figures, files["assembly.glb"], inspection, volumes)
    seconds = time.perf_counter() - t0
    return dict(design=design, sol=sol, out=out, data=data, figures=figures, files=files, page=page,
                text=page.read_text(encoding="utf-8"), volumes=volumes, inspection=inspection,
                write_s=seconds)


class _Tags(HTMLParser):
    """Every tag with its attributes, and the text of every table cell."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags, self.cells, self.headers = [], [], []
        self._cell = None

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag in ("td", "th"):
            self._cell = [tag, ""]

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            (self.cells if self._cell[0] == "td" else self.headers).append(self._cell[1].strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[1] += data


def _parse(text: str) -> _Tags:
    p = _Tags()
    p.feed(text)
    return p


def fx(x: float, digits: int) -> str:
    """``x`` to ``digits`` decimals as the page writes it: a rounded negative zero is 0."""
    t = f"{x:.{digits}f}"
    return t[1:] if t.startswith("-") and float(t) == 0 else t


def _without_payloads(text: str) -> str:
    """The page without its base64 payloads (figures and the GLB)."""
    text = re.sub(r'(<script type="application/octet-stream" id="hdgear-glb">)[A-Za-z0-9+/=]+', r"\1", text)
    return re.sub(r"data:[\w/+.-]+;base64,[A-Za-z0-9+/=]+", "data:", text)


def _visible_text(text: str) -> str:
    """The page without scripts, styles and base64 payloads (what a reader sees, roughly)."""
    text = re.sub(r"<script\b.*?</script>", " ", text, flags=re.S)
    text = re.sub(r"<style\b.*?</style>", " ", text, flags=re.S)
    return _without_payloads(text)


# ============================================================================ the text
def test_page_is_self_contained(built):
    text = built["text"]
    assert "http://" not in text and "https://" not in text and "//cdn" not in text
    head = text[:text.index("</head>")]
    assert f'<meta http-equiv="Content-Security-Policy" content="{CSP.replace(chr(39), "&#x27;")}">' in head
    assert head.index("Content-Security-Policy") < head.index("<style") < head.index("<script")
    tags = _parse(text).tags
    assert not [t for t, _ in tags if t in ("link", "iframe", "object", "embed", "base", "frame")]
    for tag, attrs in tags:
        for key in ("src", "href", "srcset", "data", "poster", "action", "xlink:href"):
            value = attrs.get(key)
            if value is not None:
                assert value.startswith(("data:", "#")), (tag, key, value[:80])
        assert not (tag == "script" and "src" in attrs)
    assert "@import" not in text and "url(" not in text


def test_every_figure_and_the_model_are_embedded(built):
    text, figures = built["text"], built["figures"]
    pngs = [p for p in figures if p.suffix == ".png"]
    assert len(pngs) == 10
    blobs = re.findall(r'<img src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    assert len(blobs) == len(pngs) == text.count("<img ")
    assert sorted(base64.b64decode(b) for b in blobs) == sorted(p.read_bytes() for p in pngs)
    assert len(re.findall(r"<figcaption>Figure \d+\. ", text)) == len(pngs)
    from hdgear.report.figures import FIGURES
    for stem, what in FIGURES.items():
        assert html.escape(what[1:]) in text, stem              # every caption, as figures.py names it
    glb = re.search(r'<script type="application/octet-stream" id="hdgear-glb">([A-Za-z0-9+/=]+)</script>', text)
    assert glb and base64.b64decode(glb.group(1)) == built["files"]["assembly.glb"].read_bytes()
    viewer = (Path(__file__).parents[1] / "hdgear" / "report" / "viewer.js").read_text(encoding="utf-8")
    assert viewer.strip() in text                              # the package's viewer, inlined


def test_numbers_have_units_and_no_python_literals(built):
    text = _visible_text(built["text"])
    assert not re.search(r"\b(True|False|None|nan|NaN|inf)\b", text)
    assert not re.search(r"\b(True|False|None)\b", _without_payloads(built["text"]))      # scripts included
    assert not re.search(r"(?<![\w.])[-\u2212]0(\.0*)?(?![\d.])", text), "a negative zero is shown"
    parsed = _parse(built["text"])
    bare = [c for c in parsed.cells if re.fullmatch(r"[-+]?\d+(\.\d+)?", c)]
    assert not bare, f"numbers without a unit: {bare[:10]}"
    assert len(parsed.cells) > 150
    assert not [h for h in parsed.headers if "paper" in h], "the paper's column on a design that is not the paper's"


def test_verdict_and_gear_data_carry_the_numbers(built):
    text, data, volumes = built["text"], built["data"], built["volumes"]
    c = data["check"]
    verdict = text[text.index('<section id="verdict"'):text.index("</section>")]
    assert ("No interference" if not c["interference"] else "INTERFERENCE") in verdict
    assert f"{c['max_penetration_2d_mm'] * 1e3:.3f}\u00a0µm" in verdict
    assert f"{fx(c['min_clearance_mm'] * 1e3, 3)}\u00a0µm" in verdict
    assert f"{c['engaged_teeth']} of 60 teeth" in verdict
    e = c["engaged_over_period"]
    assert f"{e['min']} to {e['max']} teeth" in verdict
    assert f"{fx(c['lost_motion_arcmin']['max'], 4)}\u00a0arcmin" in verdict
    assert "the 3D check was not run" in verdict
    assert text.index('id="verdict"') < text.index('id="view3d"') < text.index('id="gear-data"')
    # gear data: module, teeth, diameters, every design value, masses from the exact volumes
    assert "60\u00a0teeth" in text and "62\u00a0teeth" in text and "1.0000\u00a0mm" in text
    for diameter in ("60.0000", "62.0000", "78.0000", "24.0000", "70.8000", "15.0000"):
        assert f"{diameter}\u00a0mm" in text, diameter
    for key, value in data["design_values"]["flexspline"].items():
        assert f"flexspline.{key}" in text, key
    assert "tooth.rho_a" in text and "1.5\u00a0mm" in text and "0.7 (× m)" in text
    total = 0.0
    for part in ("flexspline", "circular_spline", "wave_generator"):
        v = volumes["parts"][part]["exact_volume_mm3"]
        grams = v * 1e-9 * 7850.0 * 1e3
        total += grams
        assert f"{v:.1f}\u00a0mm³" in text and f"{grams:.2f}\u00a0g" in text, part
    assert f"{total:.2f}\u00a0g" in text
    # the design's density keys (derived: steel, 7850 kg/m³) name their source
    assert "7850\u00a0kg/m³" in text
    assert all(f"design: {sec}.density" in text for sec in ("flexspline", "circular_spline", "wave"))
    # conjugate domain
    con = data["conjugate"]
    for lo, hi in con["regions_deg"].values():
        assert f"{lo:.5f}° to {hi:.5f}°" in text
    for fold in con["folds"]:
        assert f"{fold['s_mm']:.6f}\u00a0mm" in text
    assert "envelope curve 1" in text and html.escape("path of the flexspline's tip corner A") in text
    if built["inspection"] is None:
        assert "inspection dimensions (tooth thickness, pins" in text and "(nominal)" in text
    else:
        assert f"{built['inspection']['flexspline']['pin']['dimension_mm']:.4f}\u00a0mm" in text


def test_inspection_paper_column_and_densities(built, solution, tmp_path):
    """The gear data with pins (the paper's design measures them), the paper's column, and where
    the density comes from: the argument, a ``density`` design key, else steel."""
    from hdgear.analysis.inspection import inspection_data, inspection_dict
    from hdgear.report.html import render_html, write_html_report
    from hdgear.report.report import PAPER

    ins = inspection_dict(inspection_data(solution))
    design = solution.design.to_dict(resolved=True)
    design["flexspline"]["density"] = 8100.0            # a key another engineer may add
    data = dict(built["data"], paper=dict(PAPER), design=solution.design.name)
    text = render_html(data, [], None, ins, built["volumes"], {"circular_spline": 7200.0}, design)
    fs, cs = ins["flexspline"], ins["circular_spline"]
    for g in (fs, cs):
        for key in ("pitch_diameter_mm", "tip_diameter_mm", "root_diameter_mm", "tooth_thickness_arc_mm"):
            assert f"{g[key]:.4f}\u00a0mm" in text, key
        assert f"{g['pin']['pin_diameter_mm']:.4f}\u00a0mm ({g['pin_rule']})" in text
        assert f"{g['pin']['dimension_mm']:.4f}\u00a0mm" in text
    assert "(nominal)" not in text and "160\u00a0teeth" in text and "162\u00a0teeth" in text
    assert "design: flexspline.density" in text and "8100\u00a0kg/m³" in text
    assert "7200\u00a0kg/m³" in text and "design: wave.density" in text     # the derived key, steel
    v = built["volumes"]["parts"]["flexspline"]["exact_volume_mm3"]
    assert f"{v * 1e-9 * 8100.0 * 1e3:.2f}\u00a0g" in text
    heads = _parse(text).headers
    assert "paper (Wei et al. 2025)" in heads and "φ range, paper" in heads
    assert "112 of 160 teeth (70 %)" in text and "28 of 40 teeth" in text
    assert "-1.04536° to 4.90633°" in text
    assert "No assembly.glb was given" in text and "<canvas" not in text
    assert not re.search(r"\b(True|False|None)\b", _visible_text(text))
    # the explicit design wins over design.toml; written atomically, beside nothing else
    out = tmp_path / "o"
    p = write_html_report(out, data, [], None, ins, None, design=design)
    assert p == out / "report.html" and sorted(x.name for x in out.iterdir()) == ["report.html"]
    assert "No volumes were given" in p.read_text(encoding="utf-8")


# ============================================================================ the browser
@pytest.fixture(scope="module")
def opened(browser, built, tmp_path_factory):
    """The page in chromium: its DOM after the viewer ran, and a screenshot."""
    work = tmp_path_factory.mktemp("chromium")
    t0 = time.perf_counter()
    dom = run_chromium(browser, built["page"], work, "--dump-dom")
    dom_s = time.perf_counter() - t0
    assert dom.returncode == 0, dom.stderr[-2000:]
    shot = work / "report.png"
    t0 = time.perf_counter()
    run = run_chromium(browser, built["page"], work, f"--screenshot={shot}")
    shot_s = time.perf_counter() - t0
    assert run.returncode == 0 and shot.is_file(), run.stderr[-2000:]
    keep = os.environ.get("HDGEAR_KEEP_SCREENSHOT")
    if keep:
        shutil.copy(shot, keep)
    return dict(dom=dom.stdout, stderr=dom.stderr + run.stderr, shot=shot, dom_s=dom_s, shot_s=shot_s)


def test_page_runs_without_errors_or_requests(opened):
    dom = opened["dom"]
    assert body_errors(dom) == 0, re.search(r'<pre id="hdgear-errors"[^>]*>(.*?)</pre>', dom, re.S).group(1)
    assert not console_lines(opened["stderr"]), console_lines(opened["stderr"])[:5]
    assert "Uncaught" not in opened["stderr"]


def test_viewer_draws_the_parts(opened, built):
    from matplotlib.image import imread
    a = viewer_attrs(opened["dom"])
    assert a.get("data-status") == "ok", a
    assert int(a["data-triangles"]) == glb_triangles(built["files"]["assembly.glb"]) > 10000
    legend = re.search(r'<div class="hv-legend">(.*?)</div>', opened["dom"], re.S).group(1)
    for name in ("flexspline", "circular spline", "wave generator"):
        assert name in legend
    import trimesh
    lo, hi = trimesh.load(built["files"]["assembly.glb"]).bounds * 1000.0          # glTF metres → mm
    assert "bounding box " + " × ".join(f"{d:.1f}" for d in hi - lo) + " mm" in opened["dom"]
    x, y, w, h = (int(v) for v in a["data-canvas-rect"].split(","))
    assert y + h <= WINDOW[1] and x + w <= WINDOW[0], "the 3D view lies outside the screenshot"
    img = imread(opened["shot"])[..., :3]
    region = img[y + 2:y + h - 2, x + 2:x + w - 2].reshape(-1, 3)
    colours = np.unique(np.round(region * 255).astype(np.uint8), axis=0)
    drawn = np.abs(region - BACKGROUND).max(axis=1) > 0.03
    assert len(colours) > 200, f"{len(colours)} colours: the canvas is (nearly) blank"
    assert 0.10 < drawn.mean() < 0.95, f"{drawn.mean():.1%} of the canvas drawn"
    r, g, b = region.T
    orange = (r - b > 0.25) & (r > 0.35)                        # flexspline (0.80, 0.55, 0.20), shaded
    blue = (b - r > 0.2) & (b > 0.3)                             # wave generator (0.25, 0.45, 0.75)
    grey = (np.abs(b - r) < 0.2) & (b - r > 0.02) & drawn        # circular spline (0.55, 0.60, 0.68)
    assert orange.mean() > 0.005 and blue.mean() > 0.005 and grey.mean() > 0.02, \
        (orange.mean(), blue.mean(), grey.mean())


def test_viewer_reads_trs_strides_and_unindexed_primitives(browser, built, tmp_path):
    from hdgear.report.html import render_html
    glb = tmp_path / "tiny.glb"
    glb.write_bytes(tiny_glb())
    page = tmp_path / "tiny.html"
    page.write_text(render_html(built["data"], [], glb, None, None), encoding="utf-8")
    run = run_chromium(browser, page, tmp_path, "--dump-dom")
    a = viewer_attrs(run.stdout)
    assert a.get("data-status") == "ok" and a.get("data-triangles") == "3", a
    # square 0..1 scaled 2, turned 90° about Z, moved 1 along X: x -1..1, y 0..2; the triangle raised 3 m
    assert "bounding box 2000.0 × 2000.0 × 3000.0 mm" in run.stdout
    assert body_errors(run.stdout) == 0 and not console_lines(run.stderr)


def test_without_webgl_the_view_says_so(browser, built, tmp_path):
    from hdgear.report.html import render_html
    page = tmp_path / "nogl.html"
    page.write_text(render_html(built["data"], [], built["files"]["assembly.glb"], None, None), encoding="utf-8")
    run = run_chromium(browser, page, tmp_path, "--disable-webgl", "--dump-dom")
    a = viewer_attrs(run.stdout)
    assert a.get("data-status") == "no-webgl", a
    assert re.search(r'<div class="hv-message" role="alert" style="display: block;">WebGL is not available',
                     run.stdout)
    assert body_errors(run.stdout) == 0 and not console_lines(run.stderr)


def test_the_checks_see_errors_and_blocked_requests(browser, built, tmp_path):
    """The detectors above are live: a script error and a request the policy blocks are both caught."""
    from hdgear.report.html import render_html
    text = render_html(built["data"], [], None, None, None)
    bad = text.replace("</footer>", '</footer><img src="https://example.invalid/x.png" alt="">'
                                    "<script>undefinedFunction();</script>")
    page = tmp_path / "bad.html"
    page.write_text(bad, encoding="utf-8")
    run = run_chromium(browser, page, tmp_path, "--dump-dom")
    box = re.search(r'<pre id="hdgear-errors"[^>]*>(.*?)</pre>', run.stdout, re.S).group(1)
    assert body_errors(run.stdout) == 3, box           # the script error, the blocked request, the failed image
    assert "undefinedFunction is not defined" in box
    assert "policy: img-src https://example.invalid/x.png" in box
    assert "could not load: https://example.invalid/x.png" in box
    lines = console_lines(run.stderr)
    assert any("Uncaught ReferenceError" in line for line in lines)
    assert any("Content Security Policy" in line for line in lines)
