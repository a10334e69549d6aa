"""The table's retaining walls as colliding half-spaces, for the ball families (basketball, soccer).

The scene's retaining walls (envs/scene.py) are visual: the arm cannot reach them inside the mocap bounds.
A ball (condim 3: no rolling friction) that leaves the grasp or is kicked rolls, and in Meta-World the
walls (contype 0, conaffinity 1) stop it on the table. Here they are the planes of their inner faces
(plane-sphere: the cheapest pair), with the table's contact parameters (Meta-World's defaults).
"""

_WALL = (
    'type="plane" size="0.7 0.06 0.01" rgba="0 0 0 0" contype="0" conaffinity="0" friction="1 0.005 0.0001" '
    'solref="0.02 1" solimp="0.9 0.95 0.001"'
)
# Inner faces of Meta-World's walls: y = 0.21 + 0.01, y = 0.99 - 0.01, x = -0.69 + 0.01, x = 0.69 - 0.01.
WALL_PLANES = f"""
    <geom name="wall_front" pos="0 0.22 0.06" zaxis="0 1 0" {_WALL}/>
    <geom name="wall_back" pos="0 0.98 0.06" zaxis="0 -1 0" {_WALL}/>
    <geom name="wall_left" pos="-0.68 0.6 0.06" zaxis="1 0 0" {_WALL}/>
    <geom name="wall_right" pos="0.68 0.6 0.06" zaxis="-1 0 0" {_WALL}/>
"""
WALL_GEOMS = ("wall_front", "wall_back", "wall_left", "wall_right")


def wall_pairs(geom: str) -> tuple[tuple[str, str], ...]:
    """Contact pairs of `geom` (a ball) with the four wall planes."""
    return tuple((wall, geom) for wall in WALL_GEOMS)
