"""``preshape segment``: segment range data into surface features and print them."""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from preshape.errors import SegmentationError
from preshape.segmentation import Feature, Segmentation, segment
from preshape.segmentation.hoover import HooverResult, hoover_compare
from preshape.segmentation.models import Plane, fit_plane
from preshape.segmentation.segment import range_views
from preshape.sensing.readers import read_input
from preshape.sensing.scan import ScanSet


def register(subparsers: Any) -> None:
    """Add the ``segment`` subcommand."""
    parser = subparsers.add_parser(
        "segment",
        help="segment range data into plane and quadric surface features",
        description=(
            "Segment INPUT into plane, sphere, cylinder, general quadric and free-form surfaces "
            "and print "
            "the graspable features (those the 4 mm contact disk of an 8 mm fingertip fits on, "
            "of at least the tip's disk in area) in mm. INPUT is "
            "a scan file (.npz), a mesh (scanned with the striper's defaults), a depth image "
            "(.png or .npy, with --camera or its camera .json beside it), a scene (.json with "
            "'views', or a .conf of range-grid PLYs), a PLY with a range_grid, or a point "
            "cloud (.ply, .pcd), which is resampled onto one virtual range view per view id."
        ),
    )
    parser.add_argument(
        "input", metavar="INPUT", help="scan, mesh, depth image, scene or point cloud file"
    )
    add_input_arguments(parser)
    parser.add_argument(
        "--json", action="store_true", help="print the features and timings as JSON (SI units)"
    )
    parser.add_argument(
        "--figure", metavar="PNG", help="draw the patches of each view and the features from above"
    )
    parser.add_argument(
        "--evaluate",
        action="store_true",
        help=(
            "compare each view's patches with the scan's ground-truth labels "
            "(Hoover et al., T = 0.8)"
        ),
    )
    parser.set_defaults(func=run)


def add_input_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of reading INPUT: ``--camera``, ``--pose``, ``--mask`` and ``--up``."""
    parser.add_argument(
        "--camera",
        metavar="FILE",
        help="the depth image's camera: a camera .json, an .intr or a CameraInfo .yaml/.yml "
        "(default: the image's name with .json)",
    )
    parser.add_argument(
        "--pose",
        metavar="FILE",
        help="camera-to-world pose, a .tf or a 4x4 .json; overrides the camera file's pose "
        "(for a range-grid PLY: its frame's pose)",
    )
    parser.add_argument(
        "--mask", metavar="PNG", help="keep only the depth image's pixels where this is non-zero"
    )
    parser.add_argument(
        "--up",
        metavar="X,Y,Z",
        type=_up,
        help="the direction that is up in a scene, .conf or range-grid PLY: turned to +z, the "
        "lowest point put at z = 0",
    )


def _up(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected three numbers X,Y,Z, got {text!r}")
    return values


def input_options(args: argparse.Namespace) -> dict[str, Any]:
    """The reader options (:func:`~preshape.sensing.readers.read_input`) the command line
    gave."""
    names = ("camera", "pose", "mask", "up")
    return {name: getattr(args, name) for name in names if getattr(args, name) is not None}


def run(args: argparse.Namespace) -> int:
    """Read, segment, print; optionally evaluate and draw."""
    start = time.perf_counter()
    given = read_input(args.input, **input_options(args))
    # The views segmented, for the counts, the evaluation and the figure; the input itself is
    # segmented as plan segments it (a cloud as a cloud).
    data = range_views(given)
    read = time.perf_counter() - start
    if args.evaluate and any(view.labels is None for view in data.views):
        raise SegmentationError(
            f"{args.input}: --evaluate needs ground-truth labels in every view; a simulated "
            "scan of a procedural object has them"
        )
    seg = segment(given)
    evaluation = evaluate(data, seg) if args.evaluate else None
    if args.json:
        out: dict[str, Any] = {
            "features": [feature_json(f) for f in seg.features],
            "timing": seg.timings,
        }
        if evaluation is not None:
            out["evaluation"] = [evaluation_json(r) for r in evaluation]
        print(json.dumps(out, indent=2))
    else:
        print(table(seg))
        points = sum(int(view.valid.sum()) for view in data.views)
        print(
            f"{points} points in {len(data.views)} view(s) of {data.source or args.input}, "
            f"read in {read * 1e3:.0f} ms"
        )
        if evaluation is not None:
            print(evaluation_text(evaluation))
    if args.figure:
        from preshape.viz.segmentation import segmentation_figure

        segmentation_figure(seg, data, args.figure)
        if not args.json:
            print(f"wrote {args.figure}")
    return 0


def _si(value: Any) -> Any:
    arr = np.asarray(value, dtype=np.float64)
    return float(arr) if arr.ndim == 0 else arr.tolist()


def feature_json(f: Feature) -> dict[str, Any]:
    """A feature as JSON: SI units, ``normal`` the mean outward normal."""
    return {
        "id": f.id,
        "kind": f.kind,
        "params": {k: _si(v) for k, v in f.params.items()},
        "area": f.area,
        "centroid": f.centroid.tolist(),
        "normal": f.normal.tolist(),
        "n_points": len(f.points),
    }


def _describe(f: Feature) -> str:
    p = f.params
    if f.kind == "plane":
        return f"offset {float(p['offset']) * 1e3:.1f}"
    if f.kind == "sphere":
        c = np.asarray(p["centre"]) * 1e3
        return f"radius {float(p['radius']) * 1e3:.1f}, centre ({c[0]:.1f}, {c[1]:.1f}, {c[2]:.1f})"
    if f.kind == "cylinder":
        a = np.asarray(p["axis"])
        return f"radius {float(p['radius']) * 1e3:.1f}, axis ({a[0]:.2f}, {a[1]:.2f}, {a[2]:.2f})"
    if f.kind == "free-form":
        return "smooth surfaces merged" + (", inferred" if f.inferred else "")
    return "general quadric"


def table(seg: Segmentation) -> str:
    """The graspable features, one line each, in mm."""
    lines = [
        f"{len(seg.features)} graspable features ({len(seg.patches)} surfaces found) "
        f"in {seg.timings['total'] * 1e3:.0f} ms",
        f"{'id':>3}  {'kind':<8}  {'area mm2':>8}  {'centroid mm':>22}  {'normal':>19}"
        f"  {'points':>6}  {'rms mm':>6}  parameters (mm)",
    ]
    for f in seg.features:
        c = f.centroid * 1e3
        n = f.normal
        lines.append(
            f"{f.id:>3}  {f.kind:<8}  {f.area * 1e6:>8.0f}  ({c[0]:6.1f}, {c[1]:6.1f}, {c[2]:6.1f})"
            f"  ({n[0]:5.2f}, {n[1]:5.2f}, {n[2]:5.2f})  {len(f.points):>6}"
            f"  {f.residual * 1e3:>6.3f}  {_describe(f)}"
        )
    return "\n".join(lines)


def evaluate(scans: ScanSet, seg: Segmentation) -> list[HooverResult]:
    """Hoover comparison of each view with its ground truth.

    The truth's plane normals, which a scan file does not hold, are total least-squares fits to
    each true surface's points, turned towards the sensor; the angle error uses the pairs whose
    machine patches are planes.
    """
    seg_normals = {p.id: np.asarray(p.params["normal"]) for p in seg.patches if p.kind == "plane"}
    results = []
    for view, labels in zip(scans.views, seg.labels, strict=True):
        assert view.labels is not None  # checked by run()
        points = view.points_world()
        toward = -view.T_world_sensor[:3, 2]
        truth_normals = {}
        for t in np.unique(view.labels[view.labels >= 0]):
            plane = fit_plane(points[view.labels == t])
            if isinstance(plane, Plane):
                truth_normals[int(t)] = plane.normal * (1.0 if plane.normal @ toward > 0 else -1.0)
        results.append(
            hoover_compare(
                view.labels, labels, truth_normals=truth_normals, seg_normals=seg_normals
            )
        )
    return results


def evaluation_json(r: HooverResult) -> dict[str, Any]:
    """A Hoover result as JSON (angles in radians)."""
    return {
        **r.counts(),
        "tolerance": r.tolerance,
        "mean_angle_error": None if not r.angle_errors else r.mean_angle_error,
        "correct_pairs": [list(p) for p in r.correct],
    }


def evaluation_text(results: list[HooverResult]) -> str:
    """One line per view: the Hoover counts and the mean angle error in degrees."""
    lines = [f"evaluation against ground truth (Hoover et al., T = {results[0].tolerance}):"]
    for i, r in enumerate(results):
        c = r.counts()
        angle = (
            f"{np.degrees(r.mean_angle_error):.2f} deg over {len(r.angle_errors)} pairs"
            if r.angle_errors
            else "no adjacent plane pair"
        )
        lines.append(
            f"  view {i}: {c['correct']} correct, {c['over']} over, {c['under']} under, "
            f"{c['missed']} missed, {c['noise']} noise; mean adjacent-plane angle error {angle}"
        )
    return "\n".join(lines)
