"""Frequency response of the forced Duffing oscillator by harmonic-balance continuation, with
its refined folds and the backbone curve: writes ``docs/figures/duffing_frequency_response.png``.

``q'' + 0.05 q' + q + 0.1 q^3 = 0.18 cos(Omega t)``, Omega 0.8 -> 2.2 (both folds), 25
collocation points, Hill stability; backbone of ``q'' + q + 0.1 q^3 = 0``
(:func:`problems.nnm.duffing_backbone`), checked against the exact elliptic frequency.

    MPLBACKEND=Agg python scripts/frequency_response.py [--points K] [--out PATH] [--json PATH]
"""
from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

from problems.nnm import duffing_backbone, duffing_backbone_frequency
from problems.periodic import duffing
from spectraltraj.periodic import FourierCollocation
from spectraltraj.periodic.response import frequency_response

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=80, help="continuation steps (about 2.5x as many curve points)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures" / "duffing_frequency_response.png"))
    ap.add_argument("--json", default=None, help="also write FrequencyResponse.to_dict() here")
    args = ap.parse_args(argv)
    zeta, kappa, gamma, P = 0.05, 1.0, 0.1, 0.18
    t0 = time.perf_counter()
    fr = frequency_response(duffing(zeta, kappa, gamma, P, Omega=0.8), "Omega", 0.8, 2.2, points=args.points,
                            method=FourierCollocation(points=25), backbone=duffing_backbone(kappa, gamma, 0.1),
                            backbone_points=30)
    elapsed = time.perf_counter() - t0
    print(f"success {fr.success} ({fr.reason}); {fr.values.size} curve points in {elapsed:.1f} s")
    for b in fr.folds:
        print(f"fold: Omega = {b.value:.12f}, amplitude {b.amplitude:.10f}, refined {b.refined}, "
              f"multipliers {np.round(b.multipliers, 8)}")
    bb = fr.backbone
    exact = duffing_backbone_frequency(kappa, gamma, bb.values)
    print(f"backbone: {bb.values.size} points, A {bb.values[0]:.3g} -> {bb.values[-1]:.4g}, "
          f"max |omega_HB - omega_exact| = {np.max(np.abs(bb.frequency - exact)):.2e}")
    Om, amp = fr.peak
    print(f"peak: Omega = {Om:.6f}, amplitude {amp:.6f}; backbone frequency there {bb.frequency_at(amp):.6f} "
          f"(difference {Om - bb.frequency_at(amp):+.2e}, zeta^2 = {zeta ** 2:.1e})")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    fr.plot(ax=ax)
    ax.set_title(r"Duffing $q'' + 0.05 q' + q + 0.1 q^3 = 0.18 \cos \Omega t$: harmonic balance, 25 points")
    ax.set_ylabel("max |q|")
    fig.tight_layout()
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    print(f"wrote {out}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(fr.to_dict(), indent=1))
        print(f"wrote {args.json}")
    return 0 if fr.success else 1


if __name__ == "__main__":
    raise SystemExit(main())
