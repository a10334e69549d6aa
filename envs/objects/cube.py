"""The 4 cm wooden cube on the holed table of sawyer_table_with_hole.xml, shared by sweep-into (docs/metaworld.md
§2.12) and hand-insert (docs/tasks.md): its MJCF and the table pieces it collides with (`scene.SceneSpec(...,
table="hole")`: a 5 cm slab, surface z 0.05, with a 16 x 16 cm hole centred at (0, 0.84), floor z 0).

The cube (10 g, inertia 1e5: it effectively only translates; friction 1/0.1/0.002) starts at Meta-World's MJCF
pose, z 0.02, inside the slab, and is placed per task through its free joint `objjoint`.
"""

from envs import scene

HOLE_CENTRE = (0.0, 0.84, 0.02)  # site `goal`'s MJCF position (sweep-into's fixed target)

CUBE_BODY = f"""
    <body name="obj" pos="0 0.6 0.02">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="100000 100000 100000"/>
      <geom name="objGeom" type="box" size="0.02 0.02 0.02" rgba="0 0 1 1" {scene.object_contact("1 0.1 0.002")}/>
    </body>
    <site name="goal" pos="0 0.84 0.02" size="0.02" rgba="0 0 0.8 1"/>
"""
# The holed table's pieces (envs/scene.py's `_HOLE_TABLE`), each paired with the cube.
TABLE_PIECES = ("slab_front", "slab_left", "slab_right", "slab_back", "hole_floor")
CUBE_TABLE_PAIRS = tuple((piece, "objGeom") for piece in TABLE_PIECES)
