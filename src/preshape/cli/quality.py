"""``preshape quality``: static mechanics of a set of contacts read from a JSON file.

The file holds ``{"contacts": [{"point": [x, y, z], "normal": [nx, ny, nz]}, ...]}`` in SI
units with the object's outward normals.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from preshape.arrays import FloatArray
from preshape.errors import QualityError
from preshape.files import finite_number, read_json, shown
from preshape.hand import DEFAULT_FRICTION
from preshape.quality import epsilon, force_closure, min_friction
from preshape.quality.contacts import check_coefficient, validate_contacts


def register(subparsers: Any) -> None:
    """Add the ``quality`` subcommand."""
    parser = subparsers.add_parser(
        "quality",
        help="minimum friction, force closure and Ferrari-Canny epsilon of contacts",
        description=(
            "Read contacts (points in metres, outward normals) from a JSON file and print the "
            "minimum friction coefficient for equilibrium, force closure at --mu and the "
            "Ferrari-Canny epsilon (L1) at --mu."
        ),
    )
    parser.add_argument("contacts", type=Path, metavar="CONTACTS.json")
    parser.add_argument(
        "--mu",
        type=float,
        default=DEFAULT_FRICTION,
        help="friction coefficient for force closure and epsilon (default: a hand file's "
        f"default friction, {DEFAULT_FRICTION})",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=run)


def read_contacts(path: Path) -> tuple[FloatArray, FloatArray]:
    """Points (N, 3) and unit normals (N, 3) from a contacts file; QualityError if malformed
    (including a file that is not a document :func:`preshape.files.read_json` reads)."""
    data = read_json(path, error=QualityError, what="contacts file")
    contacts = data.get("contacts") if isinstance(data, dict) else None
    if not isinstance(contacts, list):
        raise QualityError(f'{path} must hold an object with a "contacts" list')
    points: list[list[float]] = []
    normals: list[list[float]] = []
    for index, contact in enumerate(contacts):
        if not isinstance(contact, dict) or not {"point", "normal"} <= contact.keys():
            raise QualityError(f'contact {index} in {path} must have "point" and "normal"')
        for key, into in (("point", points), ("normal", normals)):
            value = contact[key]
            items = value if isinstance(value, list) else []
            numbers = [n for n in map(finite_number, items) if n is not None]
            if len(items) != 3 or len(numbers) != 3:
                raise QualityError(
                    f"contact {index} {key} in {path} must be 3 numbers, got {shown(value)}"
                )
            into.append(numbers)
    return validate_contacts(
        np.array(points, dtype=np.float64).reshape(-1, 3),
        np.array(normals, dtype=np.float64).reshape(-1, 3),
    )


def run(args: argparse.Namespace) -> int:
    """Print the quality measures of the contacts in ``args.contacts``."""
    mu = check_coefficient(args.mu, "--mu")
    points, normals = read_contacts(args.contacts)
    friction = min_friction(points, normals)
    closure = force_closure(points, normals, mu=mu)
    quality = epsilon(points, normals, mu=mu)
    if args.json:
        print(
            json.dumps(
                {
                    "min_friction": friction.mu if friction.feasible else None,
                    "force_closure": closure.closed,
                    "epsilon": quality.epsilon,
                }
            )
        )
        return 0
    if friction.feasible:
        model = "exact, planar" if friction.planar else f"3-D, within -{friction.error_bound:.3f}"
        print(f"min_friction   {friction.mu:.4f}  ({model})")
    else:
        print(f"min_friction   none  ({friction.reason})")
    verdict = "yes" if closure.closed else f"no  ({closure.reason})"
    print(f"force_closure  {verdict}  at mu = {mu:g}")
    detail = f"volume {quality.volume:.4g}" if quality else quality.reason
    scale = f"torques / {quality.length * 1e3:.1f} mm"
    print(f"epsilon        {quality.epsilon:.4f}  (L1, {scale}, {detail})")
    return 0
