"""The open 20 x 20 x 6 cm box of box-close (its box) and bin-picking (both bins): its five collision boxes.

Meta-World's `box.xml`, `binA.xml` and `binB.xml` build it from the same boxes (classes `box_col` and
`bin_col`: condim 3, solref (0.01, 1), solimp (0.99, 0.99, 0.01), default friction; static here, so their
masses do not matter) under a visual mesh. Which of them collide is each family's own (measured).
"""

from envs import scene

# part -> (local position, half-size), m, in the box's frame (its origin on the table, at the bottom's centre).
OPEN_BOX_PARTS = {
    "front": ((0.0, -0.095, 0.03), (0.1, 0.005, 0.03)),
    "back": ((0.0, 0.095, 0.03), (0.1, 0.005, 0.03)),
    "right": ((0.095, 0.0, 0.03), (0.005, 0.09, 0.03)),
    "left": ((-0.095, 0.0, 0.03), (0.005, 0.09, 0.03)),
    "bottom": ((0.0, 0.0, 0.005), (0.1, 0.1, 0.005)),
}


def open_box_geoms(prefix: str, colliding: tuple[str, ...], rgba: str) -> str:
    """MJCF geoms of the open box; the parts in `colliding` are named `<prefix>_<part>` and carry the contact
    parameters (pair them explicitly), the others are visual.

    Raises:
      ValueError: naming a part in `colliding` that is not one of OPEN_BOX_PARTS.
    """
    unknown = set(colliding) - set(OPEN_BOX_PARTS)
    if unknown:
        raise ValueError(f"unknown open-box parts {sorted(unknown)}; the parts: {', '.join(OPEN_BOX_PARTS)}")
    fmt = lambda v: " ".join(f"{x:g}" for x in v)
    geoms = []
    for part, (pos, size) in OPEN_BOX_PARTS.items():
        attrs = f'name="{prefix}_{part}" {scene.object_contact()}' if part in colliding else scene.VISUAL
        geoms.append(f'<geom type="box" pos="{fmt(pos)}" size="{fmt(size)}" rgba="{rgba}" {attrs}/>')
    return "\n        ".join(geoms)
