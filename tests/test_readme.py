"""The README is the front door: every example in it runs, and what it shows is what it prints.

* every ```python block is executed in a fresh namespace (in a temporary directory); the
  blocks carry their own assertions (literature values, identities), so a block that
  runs but gives a different answer fails here;
* every ```console block preceded by ``<!-- readme-test: run -->`` is run through a
  subprocess; each output line it shows must appear in the real output (timings, the
  ``wall [s]`` column, round-off-level numbers < 1e-12 and lines reading ``...`` are
  wildcards);
* the "Quick start" has exactly two commands, the second byte-identical to the test
  command of ``.ci/run``; the first one's main job is one of the runnable examples;
* relative links and images resolve, and the figures stay small.

After a deliberate change of results: ``python tests/test_readme.py --refresh`` rewrites the
shown output of the runnable console blocks from real runs.
"""
from __future__ import annotations

import os
import pathlib
import re
import shlex
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TEXT = README.read_text(encoding="utf-8")
RUN_MARK = "<!-- readme-test: run -->"

# ```lang ... ``` fences at the start of a line; group 1 = the text just before the fence
_FENCE = re.compile(r"^```(\w*)[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


def _blocks(text: str):
    """(language, body, runnable, line number) of every fenced block."""
    out = []
    for m in _FENCE.finditer(text):
        before = text[:m.start()].rstrip().splitlines()
        runnable = bool(before) and before[-1].strip() == RUN_MARK
        out.append((m.group(1), m.group(2), runnable, text.count("\n", 0, m.start()) + 1))
    return out


BLOCKS = _blocks(TEXT)
PYTHON = [(body, line) for lang, body, _, line in BLOCKS if lang == "python"]
CONSOLE = [(body, line) for lang, body, run, line in BLOCKS if lang == "console" and run]


def _section(title: str) -> str:
    m = re.search(rf"^## {re.escape(title)}[ \t]*\n(.*?)(?=^## |\Z)", TEXT, re.S | re.M)
    assert m, f"README has no '## {title}' section"
    return m.group(1)


def _quick_start_commands() -> list[str]:
    cmds = []
    for m in _FENCE.finditer(_section("Quick start")):
        cmds += [ln for ln in m.group(2).splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    return cmds


def _env() -> dict:
    env = dict(os.environ, MPLBACKEND="Agg", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


# ----------------------------------------------------------------------------- structure
def test_readme_has_examples_for_each_job():
    assert len(PYTHON) >= 3, "expected a Python example for slew, periodic orbit and comparison"
    firsts = [shlex.split(body.splitlines()[0].lstrip("$ "))[:2] for body, _ in CONSOLE]
    for job in ("slew", "periodic", "compare"):
        assert ["spectraltraj", job] in firsts, f"no runnable `spectraltraj {job}` example"


def test_quick_start_has_exactly_the_two_commands():
    cmds = _quick_start_commands()
    assert len(cmds) == 2, f"Quick start must hold exactly two commands, found {cmds}"
    install, test_cmd = cmds
    assert install.startswith("python -m pip install . && spectraltraj ")
    ci = [ln for ln in (ROOT / ".ci" / "run").read_text().splitlines() if ln.startswith("python -m pip install")]
    assert ci == [test_cmd], f".ci/run runs {ci}, README says {test_cmd!r}"
    # the main job is shown, with its output, among the runnable examples
    main_job = install.split("&&", 1)[1].strip()
    assert any(body.splitlines()[0].lstrip("$ ").strip() == main_job for body, _ in CONSOLE), main_job


def test_links_and_figures_exist():
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", TEXT)
    local = [t for t in targets if not re.match(r"[a-z]+://", t)]
    assert local, "README links nothing in docs/"
    for t in local:
        assert (ROOT / t).exists(), f"README links {t}, which does not exist"
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", TEXT)
    assert len(images) >= 3
    for img in images:
        p = ROOT / img
        assert p.suffix == ".png" and 1000 < p.stat().st_size < 200_000, (img, p.stat().st_size)
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (ROOT / "docs" / "index.md").exists()


# ----------------------------------------------------------------------------- python blocks
@pytest.mark.parametrize("body,line", PYTHON, ids=[f"line{ln}" for _, ln in PYTHON])
def test_python_example(body, line, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    assert "assert " in body, f"the README example at line {line} checks nothing"
    code_lines = [ln for ln in body.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    assert len(code_lines) <= 10, f"the README example at line {line} has {len(code_lines)} lines (keep it <= 10)"
    code = compile(body, f"README.md:{line}", "exec")
    exec(code, {"__name__": "__readme__"})  # noqa: S102 - the README's own code


# ----------------------------------------------------------------------------- console blocks
_NUM = re.compile(r"([-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?)")
ROUNDOFF = 1e-12  # residuals and defects below this are round-off: any such value matches


def _same_text(shown: str, real: str, wildcard_all: bool = False) -> bool:
    """Equal apart from timings (a number followed by " s"), round-off-level numbers,
    and everything when ``wildcard_all`` (the wall-time cell)."""
    if wildcard_all:
        return True
    a, b = _NUM.split(shown.strip()), _NUM.split(real.strip())
    if len(a) != len(b):
        return False
    for k, (x, y) in enumerate(zip(a, b)):
        if k % 2 == 0:  # text between numbers
            if x != y:
                return False
        elif x != y:
            timing = k + 1 < len(a) and re.match(r" s\b", a[k + 1])
            roundoff = abs(float(x)) < ROUNDOFF and abs(float(y)) < ROUNDOFF
            if not (timing or roundoff):
                return False
    return True


def _line_matches(shown: str, real: str, wall_col) -> bool:
    if shown.startswith("|"):
        cs, cr = shown.strip().strip("|").split("|"), real.strip().strip("|").split("|")
        return len(cs) == len(cr) and all(_same_text(x, y, k == wall_col) for k, (x, y) in enumerate(zip(cs, cr)))
    return _same_text(shown.rstrip(), real.rstrip())


def _argv(cmd: str) -> list[str]:
    argv = shlex.split(cmd)
    assert argv[0] == "spectraltraj", f"runnable examples call `spectraltraj`, got {cmd!r}"
    return [sys.executable, "-m", "spectraltraj.cli", *argv[1:]]


def _shown(body: str):
    lines = body.rstrip("\n").splitlines()
    assert lines[0].startswith("$ "), "a runnable console block starts with `$ command`"
    cmd, out = lines[0][2:], lines[1:]
    while out and out[0].startswith("> "):  # continuation lines of the command
        cmd = cmd.rstrip("\\ ") + " " + out.pop(0)[2:]
    return cmd, out


@pytest.mark.parametrize("body,line", CONSOLE, ids=[f"line{ln}" for _, ln in CONSOLE])
def test_console_example(body, line, tmp_path):
    cmd, shown = _shown(body)
    proc = subprocess.run(_argv(cmd), cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, f"README.md:{line} `{cmd}` exited {proc.returncode}: {proc.stderr[-2000:]}"
    real = [ln.rstrip() for ln in proc.stdout.splitlines()]
    wall_col = None
    for ln in shown:
        if ln.startswith("| transcription"):
            heads = [h.strip() for h in ln.strip().strip("|").split("|")]
            wall_col = heads.index("wall [s]") if "wall [s]" in heads else None
    checked = 0
    for ln in shown:
        if not ln.strip() or ln.strip() == "...":
            continue
        assert any(_line_matches(ln, r, wall_col) for r in real), (
            f"README.md:{line} shows {ln!r}, but `{cmd}` printed:\n" + "\n".join(real))
        checked += 1
    assert checked >= 1, f"README.md:{line} shows no output of `{cmd}`"
    # files the command claims to write exist and are not empty
    for m in re.finditer(r"--(?:json|plot|plot-dir|table)\s+(\S+)", cmd):
        p = tmp_path / m.group(1)
        assert p.exists() and (p.is_dir() or p.stat().st_size > 100), m.group(1)


# ----------------------------------------------------------------------------- refresh
def refresh_readme() -> None:
    """Re-run every runnable console block and write its real output into README.md.

    ``python tests/test_readme.py --refresh`` after a deliberate change of results; lines
    after the first ``wrote ...`` are trimmed to ``...`` where the README already trims.
    """
    import tempfile

    block = re.compile(r"(" + re.escape(RUN_MARK) + r"\n```console\n)(.*?)(^```)", re.S | re.M)

    def run(m):
        cmd, shown = _shown(m.group(2))
        with tempfile.TemporaryDirectory() as d:
            proc = subprocess.run(_argv(cmd), cwd=d, env=_env(), capture_output=True, text=True)
        out = [ln.rstrip() for ln in proc.stdout.splitlines()]
        print(f"rc={proc.returncode}  {cmd}")
        if shown and shown[-1].strip() == "...":
            cut = next((i for i, ln in enumerate(out) if ln.startswith("wrote")), len(out) - 1)
            out = out[:cut + 1] + ["..."]
        return m.group(1) + "$ " + cmd + "\n" + "\n".join(out) + "\n" + m.group(3)

    README.write_text(block.sub(run, README.read_text(encoding="utf-8")), encoding="utf-8")


if __name__ == "__main__":
    if sys.argv[1:] == ["--refresh"]:
        refresh_readme()
    else:
        sys.exit(f"usage: python {sys.argv[0]} --refresh")
