"""What planning one grasping set takes besides the set: the same for every set of a plan."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from preshape.hand import Hand, Preshape
from preshape.planning.obstacles import Obstacles
from preshape.planning.options import PlanOptions
from preshape.planning.preshapes import PreshapeTable
from preshape.planning.sets import FeatureLike


@dataclass(frozen=True, eq=False)
class PlanContext:
    """The ``features`` by id, the task preshape ``table`` of the hand (which holds the hand
    and the task), the ``obstacles``, the ``wrist_error`` box's half-widths (x, y, z) m in
    the palm frame, and the ``options``."""

    features: Mapping[int, FeatureLike]
    table: PreshapeTable
    obstacles: Obstacles
    wrist_error: tuple[float, float, float]
    options: PlanOptions

    @property
    def hand(self) -> Hand:
        """The hand planned for, the table's."""
        return self.table.hand

    @property
    def task(self) -> Preshape:
        """The task preshape planned, the table's."""
        return self.table.task
