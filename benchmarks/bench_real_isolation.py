"""The table, the world frame and the objects isolated in real depth images, on one core.

Over the GQ-CNN clutter images (``shared/real/gqcnn`` beside the repository, or ``--data
DIR``; skipped when absent): per image, the table fitted by :func:`preshape.sensing.table.level`
from the calibrated pose (its tilt from the pose's up axis and its height in that pose), the
warnings, and the objects of :func:`preshape.sensing.isolate.isolate_objects` against the
connected components (8-connected) of the image's mask: the components of at least the
isolation's least footprint (``MIN_AREA``, measured the same way), how many objects were
found, how many components an object matches with IoU >= 0.5 (over the pixels with depth)
and the mean of each component's best IoU. Smaller components (the masks' specks) are
counted apart. As the masks' components hold touching objects whole, where isolation parts
them, each component is also scored against the union of the objects lying mostly within it
("group", "gIoU"); "extra" counts the objects lying mostly outside every component. Then the
medians of the fit's and the isolation's CPU times
(``time.process_time``) over all images. Target: >= 90 % of the components matched.

Run ``python3 benchmarks/bench_real_isolation.py [--data DIR] [--repeat N]``.
"""

from __future__ import annotations

from timing import one_core

one_core()  # before numpy loads

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import TypeVar  # noqa: E402

import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402
from scipy import ndimage  # noqa: E402

from preshape.arrays import BoolArray, FloatArray  # noqa: E402
from preshape.sensing.isolate import GAP, MIN_AREA, footprint_area, isolate_objects  # noqa: E402
from preshape.sensing.table import level  # noqa: E402

# Camera folder, its intrinsics and its pose files, under gqcnn/calib.
CAMERAS = {
    "primesense": ("primesense.intr", "primesense.tf"),
    "phoxi": ("phoxi.intr", "phoxi_to_world.tf"),
}
IMAGES = range(5)
T = TypeVar("T")


def default_data() -> Path | None:
    """The first ``shared/real/gqcnn`` folder beside the repository or one of its parents."""
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "shared" / "real" / "gqcnn"
        if (candidate / "clutter").is_dir():
            return candidate
    return None


def camera(folder: Path, name: str) -> tuple[tuple[float, float, float, float], FloatArray]:
    """(fx, fy, cx, cy) of the ``.intr`` JSON and the camera-to-world pose of the ``.tf``
    text (line 3 the translation, lines 4-6 the rotation's rows)."""
    intr_name, tf_name = CAMERAS[name]
    intr = json.loads((folder / "calib" / name / intr_name).read_text())
    lines = (folder / "calib" / name / tf_name).read_text().splitlines()
    pose = np.eye(4)
    pose[:3, 3] = [float(v) for v in lines[2].split()]
    pose[:3, :3] = [[float(v) for v in line.split()] for line in lines[3:6]]
    return (intr["_fx"], intr["_fy"], intr["_cx"], intr["_cy"]), pose


def back_project(depth: FloatArray, k: tuple[float, float, float, float]) -> FloatArray:
    """(H, W, 3) camera-frame points of a depth image (m; 0 = no return, NaN there)."""
    fx, fy, cx, cy = k
    z = np.where(depth > 0, depth, np.nan)
    rows, cols = np.mgrid[0 : depth.shape[0], 0 : depth.shape[1]]
    return np.stack([(cols - cx) * z / fx, (rows - cy) * z / fy, z], axis=-1)


def timed(fn: Callable[[], T], repeat: int) -> tuple[T, float]:
    """``fn()``'s value and its median CPU time (s) over ``repeat`` runs."""
    times, value = [], fn()
    for _ in range(repeat):
        start = time.process_time()
        value = fn()
        times.append(time.process_time() - start)
    return value, statistics.median(times)


def iou(a: BoolArray, b: BoolArray) -> float:
    """The intersection over union of two masks."""
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 0.0


def mean(values: list[float]) -> float:
    return statistics.mean(values) if values else 0.0


def match(
    components: list[BoolArray], objects: list[BoolArray]
) -> tuple[list[float], list[float], int]:
    """Per mask component, the best IoU of one object (strict) and the IoU of the union of
    the objects that lie mostly within it (grouped: a component of touching objects that
    were isolated apart); and the number of objects mostly outside every component."""
    strict = [max((iou(c, o) for o in objects), default=0.0) for c in components]
    home = []
    for o in objects:
        overlaps = [np.count_nonzero(c & o) for c in components]
        best = int(np.argmax(overlaps)) if overlaps else -1
        home.append(best if best >= 0 and overlaps[best] >= 0.5 * np.count_nonzero(o) else -1)
    grouped = []
    for k, c in enumerate(components):
        mine = [o for o, h in zip(objects, home, strict=True) if h == k]
        grouped.append(iou(c, np.logical_or.reduce(mine)) if mine else 0.0)
    return strict, grouped, home.count(-1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=None, help="the gqcnn folder")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per image")
    parser.add_argument("--gap", type=float, default=GAP, help="the objects' gap (m)")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    data = args.data or default_data()
    if data is None or not (data / "clutter").is_dir():
        print("real depth images: skipped (no shared/real/gqcnn/clutter; pass --data DIR)")
        return
    print(
        f"{'image':<14s} {'tilt':>5s} {'table z':>8s} {'inl':>5s} {'rms':>5s} {'comps':>5s} "
        f"{'small':>5s} {'found':>5s} {'extra':>5s} {'match':>5s} {'mIoU':>5s} {'group':>5s} "
        f"{'gIoU':>5s}  warnings"
    )
    print(f"{'':<14s} {'deg':>5s} {'mm':>8s} {'%':>5s} {'mm':>5s}")
    fits, isolations = [], []
    total_components = total_matched = total_grouped = 0
    for name in CAMERAS:
        k, pose = camera(data, name)
        for i in IMAGES:
            depth = np.load(data / "clutter" / name / f"depth_{i}.npy")[..., 0].astype(np.float64)
            sensor = back_project(depth, k)
            levelled, fit_time = timed(
                lambda s=sensor, p=pose: level(s, T_world_sensor=p), args.repeat
            )
            T_ws = levelled.T_world_sensor
            world = sensor @ T_ws[:3, :3].T + T_ws[:3, 3]
            plane = levelled.plane_world
            isolation, isolate_time = timed(
                lambda w=world, p=plane: isolate_objects(w, p, gap=args.gap), args.repeat
            )
            fits.append(fit_time)
            isolations.append(isolate_time)
            mask = np.asarray(Image.open(data / "clutter" / name / f"segmask_{i}.png")) > 0
            valid = np.isfinite(world[..., 2])
            regions, count = ndimage.label(mask & valid, structure=np.ones((3, 3)))
            components, small = [], 0
            for label in range(1, count + 1):
                pixels = regions == label
                if footprint_area(world[pixels], plane) >= MIN_AREA:
                    components.append(pixels)
                else:
                    small += 1
            objects = [o.mask for o in isolation.objects if o.mask is not None]
            strict, grouped, extra = match(components, objects)
            matched, grouped_matched = sum(v >= 0.5 for v in strict), sum(v >= 0.5 for v in grouped)
            total_components += len(components)
            total_matched += matched
            total_grouped += grouped_matched
            correction = levelled.correction
            assert correction is not None
            warnings = "; ".join(w.kind.value for w in levelled.warnings) or "-"
            print(
                f"{name + ' ' + str(i):<14s} {correction.tilt_degrees:5.2f} "
                f"{-correction.shift * 1e3:8.1f} {levelled.plane.inlier_fraction * 100:5.1f} "
                f"{levelled.plane.rms * 1e3:5.2f} {len(components):5d} {small:5d} "
                f"{len(isolation.objects):5d} {extra:5d} {matched:5d} {mean(strict):5.2f} "
                f"{grouped_matched:5d} {mean(grouped):5.2f}  {warnings}"
            )
    share = total_matched / total_components if total_components else 0.0
    grouped_share = total_grouped / total_components if total_components else 0.0
    print(
        f"\nmatched with IoU >= 0.5: {total_matched} of {total_components} components "
        f"({share:.0%}; target >= 90%); as groups of objects: {total_grouped} "
        f"({grouped_share:.0%})"
    )
    print(
        f"median CPU: table fit and level {statistics.median(fits) * 1e3:.1f} ms, "
        f"isolation {statistics.median(isolations) * 1e3:.1f} ms"
    )


if __name__ == "__main__":
    main()
