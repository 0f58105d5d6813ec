import subprocess
import sys

import pytest


@pytest.mark.parametrize("module", ["spectraltraj.cli", "spectraltraj"])
def test_cli_help(module):
    r = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    assert "spectraltraj" in r.stdout
