import subprocess, sys


def test_cli_help():
    r = subprocess.run([sys.executable, "-m", "spectraltraj.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    assert "spectraltraj" in r.stdout
