"""``python -m model``: reproduce the paper's printed model figures.

Prints the chi-estimator's stiffness at the Table 1 nominal and Table 2
prototype designs beside Eq. 12 / Eq. 19, and the exact transient's peak
loads for both printed (k, c) sets under the Eq. 18 conditions.
"""

from __future__ import annotations

import argparse
import sys

from . import PRESETS, JointDesign, MassProperties, __version__, simulate, stiffness


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m model",
        description="Print the chi-estimator's stiffness (Eq. 13-16) at the Table 1 nominal\n"
        "and Table 2 prototype designs beside Eq. 12 / Eq. 19, and the exact transient\n"
        "after latch for the printed (k, c) sets under the Eq. 18 conditions.",
        epilog="""exit status:
  0    success (the tables are printed; nothing is written)
  2    bad command-line arguments

example:
  python -m model
""",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    ap.parse_args(argv)
    rows = [
        ("nominal (Table 1)", JointDesign.nominal(), PRESETS["nominal"]),
        ("prototype (Table 2)", JointDesign.prototype(), PRESETS["prototype"]),
    ]
    print("Joint stiffness: chi-estimator (Eq. 13-16) vs printed (Eq. 12 / Eq. 19)")
    print(f"{'design':22s} {'k':8s} {'model':>10s} {'paper':>10s} {'diff':>8s}")
    for name, d, pre in rows:
        k = stiffness(d)
        for label, model_v, paper_v in (
            ("k_x", k.k_x, pre.k_x),
            ("k_z", k.k_z, pre.k_z),
            ("k_theta", k.k_theta, pre.k_theta),
        ):
            print(
                f"{name:22s} {label:8s} {model_v:10.4g} {paper_v:10.4g} "
                f"{100 * (model_v / paper_v - 1):+7.2f}%"
            )
    print()
    print("Transient after latch, Eq. 18 conditions, FEM mock-up, printed (k, c) sets")
    fem = MassProperties.fem_mockup()
    for fid in ("paper", "rigid-body"):
        for name, _, pre in rows:
            r = simulate(pre, fem, fidelity=fid)
            print(
                f"{fid:10s} {name:22s} peak F_z {r.peak('F_z'):.4f} N, "
                f"peak T_y {1e3 * r.peak('T_y'):.2f} mN m, "
                f"t50(F_z) {r.envelope_time('F_z', 0.5):.3f} s, "
                f"f = {', '.join(f'{f:.2f}' for f in r.frequencies)} Hz"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
