"""Benchmark: spectraltraj.kinematics vs scipy.spatial.transform.Rotation on 10⁶ rotations.

Run:  /work/venv/bin/python scripts/bench_kinematics.py [--n 1000000] [--repeat 5]
Prints best-of-repeat times and the ratio scipy/ours (> 1: ours faster), and writes the table
into the "kinematics" section of docs/benchmarks.md.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation as Rot

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import spectraltraj.kinematics as kin  # noqa: E402
from _benchdoc import write_section  # noqa: E402


def best(f, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-write", action="store_true", help="do not update docs/benchmarks.md")
    a = ap.parse_args(argv)
    n = a.n
    r1, r2 = Rot.random(n, random_state=1), Rot.random(n, random_state=2)
    q1, q2 = kin.quat_from_scipy(r1.as_quat()), kin.quat_from_scipy(r2.as_quat())
    M1, M2 = r1.as_matrix(), r2.as_matrix()
    rv = r1.as_rotvec()
    # correctness of what is timed
    assert np.allclose(kin.quat_to_matrix(q1), M1, atol=1e-14)
    assert np.allclose(np.abs(kin.matrix_to_quat(M1)), np.abs(q1), atol=1e-14)
    assert np.allclose(kin.quat_to_matrix(kin.quat_mul(q1, q2)), (r1 * r2).as_matrix(), atol=1e-13)
    cases = [
        ("quat → matrix", lambda: kin.quat_to_matrix(q1), lambda: r1.as_matrix()),
        ("quat → matrix, normalize=True (scipy: from_quat + as_matrix)",
         lambda: kin.quat_to_matrix(q1, normalize=True), lambda: Rot.from_quat(r1.as_quat()).as_matrix()),
        ("matrix → quat", lambda: kin.matrix_to_quat(M1), lambda: Rot.from_matrix(M1).as_quat()),
        ("composition (quat_mul)", lambda: kin.quat_mul(q1, q2), lambda: (r1 * r2).as_quat()),
        ("composition (matrix @)", lambda: M1 @ M2, lambda: (r1 * r2).as_matrix()),
        ("exp_so3 (rotvec → matrix)", lambda: kin.exp_so3(rv),
         lambda: Rot.from_rotvec(rv).as_matrix()),
        ("log_so3 (matrix → rotvec)", lambda: kin.log_so3(M1),
         lambda: Rot.from_matrix(M1).as_rotvec()),
    ]
    rows = ["| operation (n = %d) | spectraltraj [ms] | scipy [ms] | ratio scipy/ours |" % n,
            "|---|---:|---:|---:|"]
    for name, ours, ref in cases:
        t_o, t_r = best(ours, a.repeat), best(ref, a.repeat)
        line = f"| {name} | {1e3 * t_o:.1f} | {1e3 * t_r:.1f} | {t_r / t_o:.2f} |"
        print(line)
        rows.append(line)
    notes = ("\nCommand: `OPENBLAS_NUM_THREADS=1 /work/venv/bin/python scripts/bench_kinematics.py --n %d --repeat %d`. "
             "Best of %d runs in one process on a shared, loaded 2-core machine (absolute times "
             "are noisy; compare ratios). Ours always includes input validation (unit norm, "
             "orthogonality, det, NaN checks). scipy: `as_matrix()` of an existing `Rotation` "
             "(no validation), `from_matrix` (includes scipy's own orthogonalisation), "
             "`r1 * r2` composition of `Rotation` objects; rows with a scipy constructor time "
             "construction + conversion on both sides. "
             "Why quat → matrix stays below parity: scipy's `as_matrix` is one compiled loop "
             "over already-normalised quaternions writing the output once; ours is the shared "
             "numpy/CasADi kernel, i.e. ~26 ufunc passes per chunk of `_backend.CHUNK` "
             "rotations plus one transposing copy into the contiguous (n, 3, 3) output and the "
             "(sqrt-free, in-chunk) unit-norm check; exp_so3 is bounded by the two `np.sin` "
             "passes and the same output copy."
             % (n, a.repeat, a.repeat))
    text = "\n".join(rows) + "\n" + notes
    if not a.no_write:
        write_section("kinematics", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
