"""Draw a plan seen from above and from the side (docs/execution.png): objects, hand path, S and E points.

    python bench/plot_plan.py PLAN.json OUT.png
"""

from __future__ import annotations

import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sec_format.execution.planning import plan_from_dict  # noqa: E402


def main(plan_path: str, out: str) -> None:
    with open(plan_path) as fh:
        p = plan_from_dict(json.load(fh), plan_path)
    fig, (top, side) = plt.subplots(1, 2, figsize=(9, 4))
    for i, o in enumerate(p.scene.objects):
        c = o.corners()
        ring = c[[0, 2, 6, 4, 0]]  # the bottom face, around
        top.fill(ring[:, 0], ring[:, 1], alpha=0.4, label=f"{o.id} ({o.label})")
    pts = np.array([p.motions[0].start] + [m.end for m in p.motions])
    for ax, (a, b) in ((top, (0, 1)), (side, (0, 2))):
        ax.plot(pts[:, a], pts[:, b], "-", color="goldenrod", lw=1.5)
        for i, m in enumerate(p.motions):
            ax.plot(m.end[a], m.end[b], "o", color=f"C{i % 10}", ms=5)
            ax.annotate(f"E{i} {m.kind}", (m.end[a], m.end[b]), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    o, x = np.array(p.origin), np.array(p.x_axis)
    top.annotate("", o[:2] + 0.08 * x[:2], o[:2], arrowprops={"arrowstyle": "->", "color": "k"})
    top.text(o[0], o[1], " O", fontsize=9)
    for o_ in p.scene.objects:
        side.add_patch(plt.Rectangle((o_.position[0] - o_.size[0] / 2, o_.bottom), o_.size[0], o_.size[2], alpha=0.4))
    side.axhline(0, color="k", lw=0.8)
    top.set_title("top view (x, y): hand path, segment ends E")
    side.set_title("side view (x, z)")
    top.legend(fontsize=7, loc="lower left")
    fig.suptitle(f"plan for {p.scene.id}: {p.instantiation or p.model} ({p.mode})")
    fig.tight_layout()
    fig.savefig(out, dpi=80)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
