"""``drainage indent`` end to end (subprocess, as tests/test_cli.py runs the command): a CSV with
unit headers, the printed summary in MPa, indent.json/indent.png, the calibrated-range warning
and one-line errors with exit status 2."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.science.indentation import shull_forward

ROOT = Path(__file__).resolve().parents[2]
R, DELTA, E_STAR = 3.175e-3, 54e-6, 1.39e6


def run_module(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "drainage_model.cli", *args],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


def write_data(path: Path, x_hi: float = 1.8, n: int = 20, noise: float = 0.0) -> Path:
    """Adhesive a-form data (w = 0.02 J/m^2) as a ';'-separated CRLF export with a BOM:
    force in mN, indentation and contact radius in um."""
    a = np.linspace(0.2, x_hi, n) * DELTA
    F, s = shull_forward(a, reduced_modulus=E_STAR, radius=R, thickness=DELTA,
                         adhesion_energy=0.02)
    F = F + np.random.default_rng(3).normal(0.0, noise, n)
    rows = ["# indentation, 54 um PDMS", '"force (mN)";"indentation [um]";"contact_radius [um]"']
    rows += [f"{f * 1e3:.12g};{x * 1e6:.12g};{r * 1e6:.12g}"
             for f, x, r in zip(F, s, a, strict=True)]
    path.write_bytes(b"\xef\xbb\xbf" + "\r\n".join(rows).encode() + b"\r\n")
    return path


def test_indent_end_to_end(tmp_path):
    data = write_data(tmp_path / "indent.csv", noise=2e-6)
    out = tmp_path / "out" / "fit"
    proc = run_module("indent", str(data), "--radius", "3.175 mm", "--thickness", "54 um",
                      "--output", str(out))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    text = proc.stdout
    for fragment in ("reduced modulus E*", "Young's modulus E", " MPa +- ", "nu = 0.5",
                     "points", "20", "a/delta range", "0.2 .. 1.8", "calibrated: <= 2",
                     "full friction (beta = 0.33)", "wrote "):
        assert fragment in text, fragment
    d = json.loads((out / "indent.json").read_text())
    assert d["reduced_modulus"]["value"] == pytest.approx(E_STAR, rel=0.02)
    assert abs(d["reduced_modulus"]["value"] - E_STAR) < 3 * d["reduced_modulus"]["stderr"]
    assert d["youngs_modulus"]["value"] == pytest.approx(0.75 * d["reduced_modulus"]["value"])
    assert d["points"] == 20 and d["poisson_ratio"] == 0.5 and d["friction"] == "full"
    assert d["contact_radius_to_thickness"]["min"] == pytest.approx(0.2)
    assert d["warnings"] == []
    assert (out / "indent.png").read_bytes()[:4] == b"\x89PNG"


def test_indent_warns_beyond_the_calibrated_range_in_process(tmp_path, capsys):
    data = write_data(tmp_path / "wide.csv", x_hi=2.6, n=25)
    status = cli.main(["indent", str(data), "--radius", "3.175e-3", "--thickness", "54 um",
                       "--poisson", "0.5", "--friction", "full", "-o", str(tmp_path / "o"),
                       "--no-plot"])
    out, err = capsys.readouterr()
    assert status == 0
    assert "1.3900 MPa" in out  # exact data, E* to 5 digits
    (line,) = err.splitlines()
    assert line.startswith("drainage: warning: ") and "a/delta > 2" in line
    d = json.loads((tmp_path / "o" / "indent.json").read_text())
    assert len(d["warnings"]) == 1 and "a/delta > 2" in d["warnings"][0]
    assert not (tmp_path / "o" / "indent.png").exists()


@pytest.mark.parametrize("args, fragment", [
    (["--radius", "3.175 mm", "--thickness", "54 Pa"], "--thickness"),
    (["--radius", "-1 mm", "--thickness", "54 um"], "--radius = '-1 mm' is invalid"),
    (["--radius", "3.175 mm", "--thickness", "54 um", "--poisson", "0.7"],
     "poisson ratio = 0.7"),
])
def test_indent_bad_options_exit_2(tmp_path, capsys, args, fragment):
    data = write_data(tmp_path / "d.csv")
    assert cli.main(["indent", str(data), *args]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    (line,) = err.splitlines()
    assert line.startswith("drainage: error: ") and fragment in line


def test_indent_bad_file_exit_2_and_no_output(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("force [uN],indentation [um],contact_radius [um]\n1,2,3\n4,5,-6\n")
    out = tmp_path / "never"
    proc = run_module("indent", str(bad), "--radius", "3.175 mm", "--thickness", "54 um",
                      "-o", str(out))
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.strip() == (f"drainage: error: {bad}: line 3, column 'contact_radius': "
                                   "-6e-06 m is invalid: the contact radius must be > 0 (1 "
                                   "such value(s))")
    assert not out.exists()
