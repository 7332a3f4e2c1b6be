"""Issue 13: a faster build writes the same files. Every file of a build, figures excepted, is held to
the digest recorded in ``tests/data/build_digests.json``.

The build is the 60-tooth coarse design at 4 wave-generator angles (about 20 s). Before hashing, what
differs between two builds of the same design on the same code is taken out:

* STEP: the header's time stamp, and the colour entities (STYLED_ITEM and the presentation chain),
  which OCC writes in an order that varies from run to run (the parts' colours are held by
  ``test_cad_parts``);
* DXF: only the ENTITIES section is held (ezdxf writes random GUIDs, a time stamp and its CLASS
  table in hash order into the rest);
* JSON: the stage times (``times_s``) and the DXF files' sizes (the DXF time stamp's length varies);
* the manifest (it holds the other files' hashes, time stamps included);
* the figures (PNG, SVG and PDF files, and the images ``report.html`` embeds), excepted because their
  rendering is what the speed-ups change.

Everything else must be byte for byte what it was: the STEP geometry and product structure, the STL,
3MF and GLB meshes, the DXF entities, ``profiles.csv``, every number of the report.

The digests were recorded after figures were laid out once per figure, the Fig. 6 variant solves
were shared with the report and ``assembly.step`` was composed from the parts' own STEP files. The
same comparison between that build and one of the commit before those changes (f07c30a) found
``design.toml`` different by its new ``export.figures`` key, and ``assembly.step`` (with the size
``cad_report.json`` records for it) different in its entity numbering and order: composed, not
translated again, it reads back as the same assembly (``tests/test_step_assembly.py`` holds that).
Nothing else differed. A change that alters an output on purpose re-records them, saying why
in its commit: ``python tests/test_outputs_unchanged.py --record``. The pinned dependency versions of
pyproject.toml are part of what the digests hold.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from pathlib import Path
from conftest import COARSE


DIGESTS = Path(__file__).parent / "data" / "build_digests.json"
ANGLES = 4
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


_STEP_STYLE = re.compile(rb"#\d+ = (STYLED_ITEM|PRESENTATION_STYLE_ASSIGNMENT|SURFACE_STYLE_\w+|SURFACE_SIDE_STYLE"
                         rb"|FILL_AREA_STYLE\w*|COLOUR_RGB|MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION"
                         rb"|DRAUGHTING_\w+)\(.*?;\s*", re.S)


def _drop_times(value, key=""):
    if isinstance(value, dict):
        return {k: _drop_times(v, k) for k, v in value.items()
                if k not in ("times", "times_s") and not (k == "bytes" and key.endswith(".dxf"))}
    if isinstance(value, list):
        return [_drop_times(v, key) for v in value]
    return value


def normalised(path: Path) -> bytes:
    """The file's content with what legitimately varies between identical builds taken out."""
    data = path.read_bytes()
    suffix = path.suffix.lower()
    if suffix == ".step":
        return _STEP_STYLE.sub(b"", re.sub(rb"FILE_NAME\(.*?\);", b"FILE_NAME();", data, count=1, flags=re.S))
    if suffix == ".dxf":
        start = data.index(b"\nENTITIES")
        return data[start:data.index(b"\nENDSEC", start)]
    if suffix == ".json":
        return json.dumps(_drop_times(json.loads(data)), sort_keys=True).encode()
    if suffix == ".html":
        return re.sub(rb"data:image/[a-z+]+;base64,[A-Za-z0-9+/=]+", b"IMG", data)
    return data


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(normalised(p)).hexdigest()
            for p in sorted(Path(folder).iterdir())
            if p.is_file() and p.suffix.lower() not in FIGURE_SUFFIXES and p.name != ".hdgear-manifest.json"}


def build_coarse(out: Path) -> Path:
    from hdgear.design import default_design
    from hdgear.pipeline import build
    build(default_design().with_changes(**COARSE), out, angles=ANGLES)
    return out


def test_every_file_but_the_figures_is_as_recorded(tmp_path):
    recorded = json.loads(DIGESTS.read_text(encoding="utf-8"))
    now = digests(build_coarse(tmp_path / "out"))
    assert sorted(now) == sorted(recorded["files"]), "the build writes other files than recorded"
    changed = [name for name in now if now[name] != recorded["files"][name]]
    assert not changed, f"these files differ from the recorded build: {changed}"


def test_the_normalisation_only_takes_out_what_varies(tmp_path):
    """A STEP time stamp is taken out; a changed coordinate or a changed report number is not."""
    step = tmp_path / "a.step"
    step.write_bytes(b"HEADER;\nFILE_NAME('x','2026-01-01T00:00:00',('A'),\n ('B'),'p','s','u');\n"
                     b"DATA;\n#1 = CARTESIAN_POINT('',(1.,2.,3.));\n")
    before = normalised(step)
    step.write_bytes(step.read_bytes().replace(b"2026-01-01", b"2030-12-31"))
    assert normalised(step) == before
    step.write_bytes(step.read_bytes().replace(b"(1.,2.,3.)", b"(1.,2.,3.000001)"))
    assert normalised(step) != before
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"check": {"times": {"total": 1.0}, "min_clearance_mm": 0.001}}))
    before = normalised(report)
    report.write_text(json.dumps({"check": {"times": {"total": 9.0}, "min_clearance_mm": 0.001}}))
    assert normalised(report) == before
    report.write_text(json.dumps({"check": {"times": {"total": 9.0}, "min_clearance_mm": 0.002}}))
    assert normalised(report) != before


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        raise SystemExit("usage: python tests/test_outputs_unchanged.py --record")
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        files = digests(build_coarse(Path(tmp) / "out"))
    DIGESTS.write_text(json.dumps({"design": COARSE, "angles": ANGLES, "files": files}, indent=1) + "\n",
                       encoding="utf-8")
    print(f"recorded {len(files)} digests in {DIGESTS}")
