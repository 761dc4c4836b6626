"""Segmentation of real range data: the Stanford bunny's laser scans and PrimeSense images.

Reads ``/work/shared/real`` (or ``--real DIR``; skipped when absent). The bunny's views are
registered with bun.conf (a point p maps to R(q)^T p + t, see the data's README), turned so that
its +y is up (world z) and set on the table (lowest point z = 0); each PrimeSense depth image
gets a camera JSON from the .intr and .tf files, its table moved to z = 0 by the table's median
height within the image, and is segmented whole and restricted to its object mask. Prints per
input (the bunny without and with free-form merging, ``crease_angle`` 0 and
``FREE_FORM_ANGLE``): the surfaces found, the graspable features, the largest feature's share
of the observed area (the area of every surface found, overlaps of views counted once), the
noise model of the first view (Gaussian scale, quantisation step, sigma at the median depth)
and the time.

Run: python3 benchmarks/bench_real_segmentation.py [--real DIR] [--only bunny|primesense]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
from PIL import Image
from scipy.spatial.transform import Rotation

from preshape.segmentation import SegmentOptions, range_views, segment
from preshape.segmentation.options import FREE_FORM_ANGLE
from preshape.segmentation.view import view_noise
from preshape.sensing.readers import read_input
from preshape.sensing.scan import PointCloud, RangeScan, ScanSet

BUNNY_VIEWS = ("000", "045", "090", "180", "270", "315")
# The bunny's +y axis turned to world +z.
Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def bunny(real: Path, ids: tuple[str, ...]) -> PointCloud:
    """The bunny's views ``ids`` registered, upright and on the table."""
    conf = {}
    for line in (real / "bunny/bun.conf").read_text().splitlines():
        fields = line.split()
        if fields and fields[0] == "bmesh":
            conf[fields[1]] = np.array([float(f) for f in fields[2:]])
    points, normals, views = [], [], []
    for k, i in enumerate(ids):
        name = f"bun{i}.ply"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # plyfile on the empty range_grid rows
            cloud = read_input(real / "bunny" / name, viewpoint=[0.0, 0.0, 1.0])
        t, q = conf[name][:3], conf[name][3:]
        R = Rotation.from_quat(q).as_matrix()
        points.append((cloud.points @ R + t) @ Y_UP.T)
        normals.append(cloud.normals @ R @ Y_UP.T)
        views.append(np.full(len(cloud.points), k))
    p = np.concatenate(points)
    p[:, 2] -= p[:, 2].min()
    return PointCloud(points=p, normals=np.concatenate(normals), view_ids=np.concatenate(views))


def primesense(real: Path, i: int, tmp: Path, *, masked: bool) -> ScanSet:
    """PrimeSense image ``i`` with its camera, the table at z = 0; only the object mask's
    pixels when ``masked``."""
    calib = real / "gqcnn/calib/primesense"
    intr = json.loads((calib / "primesense.intr").read_text())
    lines = (calib / "primesense.tf").read_text().splitlines()
    T = np.eye(4)
    T[:3, 3] = [float(v) for v in lines[2].split()]
    T[:3, :3] = [[float(v) for v in row.split()] for row in lines[3:6]]
    camera = {"fx": intr["_fx"], "fy": intr["_fy"], "cx": intr["_cx"], "cy": intr["_cy"]}
    path = tmp / f"camera_{i}.json"
    path.write_text(json.dumps({**camera, "T_world_camera": T.tolist()}))
    depth_file = real / f"gqcnn/clutter/primesense/depth_{i}.npy"
    scan = read_input(depth_file, camera=path).views[0]
    # The table: the median height of the pixels off the mask.
    mask = np.asarray(Image.open(depth_file.with_name(f"segmask_{i}.png"))) > 0
    height = scan.points_world()[..., 2]
    T[2, 3] -= float(np.nanmedian(height[~mask]))
    depth = np.where(mask, scan.depth, np.nan) if masked else scan.depth
    view = RangeScan(depth=depth, T_world_sensor=T, intrinsics=scan.intrinsics)
    return ScanSet(views=(view,))


def report(name: str, data: ScanSet | PointCloud, *, crease_angle: float) -> None:
    start = time.perf_counter()
    seg = segment(data, options=SegmentOptions(crease_angle=crease_angle))
    seconds = time.perf_counter() - start
    observed = sum(p.area for p in seg.patches)
    largest = max((f.area for f in seg.features), default=0.0)
    options = SegmentOptions(noise_model="surface" if isinstance(data, PointCloud) else "auto")
    scan = range_views(data).views[0]
    noise = view_noise(scan, options)
    sigma = float(noise.sigma(np.median(scan.depth[scan.valid])))
    print(
        f"{name:<26} {len(seg.patches):>4} surfaces {len(seg.features):>3} features  largest "
        f"{largest * 1e6:>6.0f} mm² = {100 * largest / max(observed, 1e-12):5.1f}% of "
        f"{observed * 1e6:>6.0f} mm²  noise {noise.model} scale {noise.scale:.2e} step "
        f"{noise.step * 1e3:.2f} mm sigma {sigma * 1e3:.3f} mm  {seconds:5.2f} s"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--real", type=Path, default=Path("/work/shared/real"))
    parser.add_argument("--only", choices=("bunny", "primesense"))
    args = parser.parse_args()
    if not args.real.is_dir():
        print(f"skipped: {args.real} is absent")
        return
    if args.only in (None, "bunny"):
        for crease in (0.0, FREE_FORM_ANGLE):
            label = "free-form" if crease else "no free-form"
            report(f"bunny 000+180, {label}", bunny(args.real, ("000", "180")), crease_angle=crease)
            report(f"bunny, 6 views, {label}", bunny(args.real, BUNNY_VIEWS), crease_angle=crease)
    if args.only in (None, "primesense"):
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(5):
                for masked in (False, True):
                    data = primesense(args.real, i, Path(tmp), masked=masked)
                    name = f"primesense {i} {'object' if masked else 'whole'}"
                    report(name, data, crease_angle=0.0)


if __name__ == "__main__":
    main()
