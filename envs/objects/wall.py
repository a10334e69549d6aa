"""The static brick walls of the -wall families (docs/tasks.md): one box each, placed where Meta-World's MJCF puts it.

Meta-World's walls collide with everything. Under the scripted policies (measured in the real env, 20
episodes each) only button-press-wall's fingers touch theirs (1 episode of 20, where the expert lands
on the wall's top and fails; push-wall: the hand mesh on 1 step of 20 episodes), but a learned policy
heads straight for the goal behind the wall, which is what the wall is there to stop: every -wall
family pairs the gripper with it (`WALL_PAIRS`: the hand box and both fingers; push-wall also its
cylinder), at a cost of about a third of the step rate (docs/tasks.md). The geom is named `wall` and
carries Meta-World's `wall_col` contact parameters.
"""

from envs import scene

WALL_PAIRS = (("hand_box", "wall"),) + scene.finger_pairs("wall")  # the gripper against the wall
_WALL_COL = scene.object_contact()  # Meta-World's `wall_col` contact parameters


def wall_body(pos, half_size, geom_z):
    """MJCF of body `wall` at `pos` (3,) holding box geom `wall` of `half_size` (3,) at local z `geom_z`."""
    fmt = lambda v: " ".join(f"{x:g}" for x in v)  # noqa: E731
    return f"""
    <body name="wall" pos="{fmt(pos)}">
      <geom name="wall" type="box" pos="0 0 {geom_z:g}" size="{fmt(half_size)}" rgba="0.6 0.3 0.25 1" {_WALL_COL}/>
    </body>
"""


# wall.xml (button-press-wall, button-press-topdown-wall): a 20 x 2 x 15 cm wall standing on the table.
def button_wall(y):
    """The button families' wall, centred at (0.1, y) (button-press-wall: y 0.6; -topdown-wall: 0.7)."""
    return wall_body((0.1, y, 0.0), (0.1, 0.01, 0.075), 0.075)


# reach-wall / push-wall: a 24 x 2 x 12 cm wall centred at (0.1, 0.75, 0.06).
BLOCK_WALL = wall_body((0.1, 0.75, 0.06), (0.12, 0.01, 0.06), 0.0)
