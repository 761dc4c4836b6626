"""A picture of a closed grasp: MuJoCo's offscreen renderer, else a matplotlib drawing."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from preshape.errors import SimError
from preshape.sim.trial import PlannedGrasp, Simulation, TrialProtocol, closed_grasp

_SIZE = (480, 640)  # height, width (pixels); the model's offscreen buffer is as large


def _render(sim: Simulation, data: mujoco.MjData) -> np.ndarray:
    camera = mujoco.MjvCamera()
    camera.lookat[:] = data.xipos[sim.object_body]
    camera.distance, camera.azimuth, camera.elevation = 0.4, 135.0, -30.0
    with mujoco.Renderer(sim.model, *_SIZE) as renderer:
        renderer.update_scene(data, camera=camera)
        image: np.ndarray = renderer.render()
    return image


def _draw(sim: Simulation, data: mujoco.MjData, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(6.4, 4.8))
    axes = figure.add_subplot(projection="3d")
    for piece in sim.object.pieces:
        v = np.asarray(piece.vertices)
        axes.plot_trisurf(v[:, 0], v[:, 1], v[:, 2], triangles=piece.faces, color="orange")
    model = sim.model
    capsules = np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE)
    for g in capsules:
        axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * model.geom_size[g, 1]
        ends = np.array([data.geom_xpos[g] - axis, data.geom_xpos[g] + axis])
        axes.plot(*ends.T, color="steelblue", linewidth=6)
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_zlabel("z (m)")
    axes.set_aspect("equal")
    figure.savefig(path, dpi=100)
    plt.close(figure)


def snapshot(
    sim: Simulation,
    grasp: PlannedGrasp,
    path: str | Path,
    *,
    wrist_error: ArrayLike = (0.0, 0.0, 0.0),
    protocol: TrialProtocol | None = None,
) -> str:
    """Write a PNG of ``grasp`` closed on the object; returns how it was drawn
    (``"mujoco"`` or ``"matplotlib"``, when offscreen rendering is not available)."""
    data = closed_grasp(sim, grasp, wrist_error=wrist_error, protocol=protocol)
    target = Path(path)
    try:
        image = _render(sim, data)
    except Exception:  # no OpenGL context of any kind here: fall back to a drawing
        _draw(sim, data, target)
        return "matplotlib"
    from PIL import Image

    try:
        Image.fromarray(image).save(target)
    except OSError as error:
        raise SimError(f"snapshot {str(path)!r} cannot be written: {error}") from None
    return "mujoco"
