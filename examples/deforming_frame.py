"""A deforming frame: the paper's ellipse carried by a unicycle target and breathing in size.

The transformation from {I} to {P} is the target's rigid motion divided by a time-varying
scale ``s(t) = 1 + 0.3 sin(0.5 t)``, given as formulas in the inertial coordinates ``x, y``,
the time ``t`` and the target's state ``x_d, y_d, psi``. ``ExpressionTransform``
differentiates them exactly (``J``, ``dF/dzeta``, ``dF/dt``) and checks at every step that
``J`` stays invertible; the field compensates the deformation, so the path error still
converges to zero although the path grows and shrinks by 30 % in {I}.

Run: ``python examples/deforming_frame.py [OUTDIR]`` (or set ``COOPGVF_OUT``); the summary
figure is written there (a new temporary directory when neither is given).
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

import coopgvf as cg
from coopgvf.outputs.figures.panels import plot_summary

out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("COOPGVF_OUT") or
           tempfile.mkdtemp(prefix="coopgvf-example-"))
out.mkdir(parents=True, exist_ok=True)

scale = "(1 + 0.3*sin(0.5*t))"
breathing = cg.ExpressionTransform(
    [f"((x - x_d)*cos(psi) + (y - y_d)*sin(psi)) / {scale}",
     f"(-(x - x_d)*sin(psi) + (y - y_d)*cos(psi)) / {scale}"],
    zeta_names=["x_d", "y_d", "psi"],  # the state of the unicycle target, in its order
)

system = cg.CooperativeSystem(
    cg.GuidingField(cg.Ellipse(2.0, 1.0), k=[1.0, 1.0]),
    cg.Unicycle([0.0, 0.0], heading=np.pi / 4, speed=1.0, turn_rate="0.5*sin(t)"),
    positions=[[2.0, 1.0], [1.0, -2.0]],
    thetas=[0.0, 0.0],
    formation=cg.Formation(2, [(1, 2)], [np.pi / 4]),
    k_c=1.0,
    transform=breathing,
)
result = cg.simulate(system, 30.0, cg.Adaptive(rtol=1e-9, atol=1e-11))

# the path error (measured in {P}) must decay although the frame keeps deforming
worst = result.path_error.max(axis=1)
samples = {t: float(worst[np.argmin(np.abs(result.t - t))]) for t in (0.0, 10.0, 20.0, 30.0)}
if not (result.success and samples[30.0] < 1e-4 and samples[30.0] < samples[10.0] < samples[0.0]):
    sys.exit(f"deforming frame: the path error did not converge: {samples} ({result.message})")

plot_summary(result).savefig(out / "deforming_frame.png", dpi=80)
print("deforming frame: max path error " +
      ", ".join(f"{err:.1e} m at t = {t:g} s" for t, err in samples.items()) +
      f" (figure in {out})")
