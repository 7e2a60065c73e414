"""EN 50318:2002 validation end to end: the reference model through the FMUs, every quantity in its range."""
import json
import subprocess
import sys

import pytest

from tests.helpers import ROOT


@pytest.mark.slow
@pytest.mark.fmu
def test_validate_en50318_end_to_end(tmp_path):
    """The full validation through the FMUs: both speeds, every quantity within its range."""
    proc = subprocess.run([sys.executable, "-m", "master", "validate", "en50318", "--out", str(tmp_path / "v"),
                           "--build-dir", str(tmp_path / "fmus")], cwd=tmp_path, capture_output=True, text=True,
                          timeout=1200, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = json.loads((tmp_path / "v" / "validation.json").read_text())
    assert data["passed"] is True
    assert set(data["speeds"]) == {"250", "300"}
    assert (tmp_path / "v" / "validation.html").is_file()
    assert (tmp_path / "v" / "250" / "report.html").is_file()
    assert "FAIL" not in proc.stdout
