"""Hand descriptions, kinematics, task preshapes and digit trajectories.

``load_hand`` reads a built-in hand (:data:`BUILTIN_HANDS`) or a TOML / JSON description;
``forward_kinematics`` maps many joint configurations to joint and tip positions in the palm
frame; :data:`PRESHAPE_RULES` states each task preshape's rule and ``solve_preshape`` fits
it to an aperture; ``trajectory`` gives a digit trajectory from a start configuration;
:data:`STRATEGIES` lists the seven grasp strategies.
"""

from preshape.hand.io import BUILTIN_HANDS, hand_from_dict, hand_to_dict, load_hand
from preshape.hand.kinematics import (
    Capsules,
    aperture_size,
    apply_coupling,
    check_abduction,
    digit_frames,
    forward_kinematics,
    joints_from_free,
    link_capsules,
    palm_to_world,
    point_radii,
    point_speeds,
    radial_offsets,
)
from preshape.hand.model import (
    DEFAULT_FRICTION,
    ROLES,
    Abduction,
    Coupling,
    Digit,
    Hand,
    Joint,
    Link,
)
from preshape.hand.preshape import ApertureRange, PreshapeSolution, aperture_range, solve_preshape
from preshape.hand.rules import (
    MIN_LAST_LINK_ANGLE,
    PRESHAPE_RULES,
    Preshape,
    PreshapeRule,
    last_link_angle,
    preshape_feasible,
    task_deviation,
)
from preshape.hand.trajectory import (
    STRATEGIES,
    Strategy,
    Trajectory,
    TrajectoryKind,
    parse_strategy,
    trajectory,
)

__all__ = [
    "BUILTIN_HANDS",
    "DEFAULT_FRICTION",
    "MIN_LAST_LINK_ANGLE",
    "PRESHAPE_RULES",
    "ROLES",
    "STRATEGIES",
    "Abduction",
    "ApertureRange",
    "Capsules",
    "Coupling",
    "Digit",
    "Hand",
    "Joint",
    "Link",
    "Preshape",
    "PreshapeRule",
    "PreshapeSolution",
    "Strategy",
    "Trajectory",
    "TrajectoryKind",
    "aperture_range",
    "aperture_size",
    "apply_coupling",
    "check_abduction",
    "digit_frames",
    "forward_kinematics",
    "hand_from_dict",
    "hand_to_dict",
    "joints_from_free",
    "last_link_angle",
    "link_capsules",
    "load_hand",
    "palm_to_world",
    "parse_strategy",
    "point_radii",
    "point_speeds",
    "preshape_feasible",
    "radial_offsets",
    "solve_preshape",
    "task_deviation",
    "trajectory",
]
