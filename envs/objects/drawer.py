"""The drawer that drawer-close and drawer-open share (docs/metaworld.md §2.5-2.6): its MJCF, pairs and task vector."""

from envs import scene
from envs.sawyer import SawyerEnv

# Meta-World's `drawer_col` class (drawer_dependencies.xml): every collision geom of the case and the drawer
# has solref (0.01 s, 1), solimp (0.99, 0.99, 0.01 m) and the default friction; contacts come from `pairs` only.
_COL = scene.object_contact()
# Meta-World's back retaining wall (the table's box at y 0.98-1.0, default contact parameters) as the
# half-space of its inner face, y = 0.98: the shut drawer's back panel and bottom rest on it at q = 0.
_WALL = 'type="plane" size="0.7 0.06 0.01" rgba="0 0 0 0" solref="0.02 1" solimp="0.9 0.95 0.001" contype="0" conaffinity="0"'

# The drawer case (`drawer`) is a fixture placed per task (its `body_pos`). Boxes and capsules are Meta-World's
# collision geoms (drawer.xml), in the frames of `drawercase_link` and `drawer_link`. What collides is what
# touches the hand in Meta-World (docs/metaworld.md §2.5-2.6, counted over its contacts): with the drawer
# shut, the hand meets one wall at y = drawer y - 0.1 from z 0 to 0.168 (case bottom, drawer bottom, front
# panel, case top) and the handle (bar and posts). The fingers touch all of these; the hand box touches the
# front panel and the case top (Meta-World's hand mesh also brushes the bar, rarely: left out). The shut
# drawer's back panel and bottom rest on the table's back wall. The case's sides and back and the drawer's
# side panels stay visual (Meta-World's claws touched a case side 6 times in 50 episodes of RESULTS §12's policy).
DRAWER_BODIES = f"""
    <geom name="wall_back" pos="0 0.98 0.06" zaxis="0 -1 0" {_WALL}/>
    <body name="drawer" pos="0 0.9 0">
      <body name="drawercase_link" pos="0 0 0.084">
        <geom name="case_top" type="box" pos="0 0 0.076" size="0.102 0.1 0.008" rgba="0.4 0.3 0.2 1" {_COL}/>
        <geom name="case_bottom" type="box" pos="0 -0.008 -0.07" size="0.102 0.092 0.014" rgba="0.4 0.3 0.2 1"
              {_COL}/>
        <geom type="box" pos="-0.11 0 0" size="0.008 0.1 0.084" rgba="0.4 0.3 0.2 1" {scene.VISUAL}/>
        <geom type="box" pos="0.11 0 0" size="0.008 0.1 0.084" rgba="0.4 0.3 0.2 1" {scene.VISUAL}/>
        <body name="drawer_link" pos="0 -0.01 0.006">
          <inertial pos="0 -0.061579 -0.002105" quat="0.505507 0.494411 -0.494431 0.505528" mass="0.38"
                    diaginertia="0.00392953 0.00274959 0.00170839"/>
          <joint name="goal_slidey" type="slide" axis="0 1 0" range="-0.16 0" damping="2" armature="0.001"/>
          <geom name="drawer_front" type="box" pos="0 -0.082 0.008" size="0.1 0.008 0.052" rgba="0.6 0.4 0.2 1"
                {_COL}/>
          <geom name="drawer_back" type="box" pos="0 0.082 0.008" size="0.1 0.008 0.052" rgba="0.6 0.4 0.2 1"
                {_COL}/>
          <geom name="drawer_bottom" type="box" pos="0 0 -0.052" size="0.1 0.09 0.008" rgba="0.6 0.4 0.2 1"
                {_COL}/>
          <geom name="drawer_handle" type="capsule" pos="0 -0.15 0" quat="0.707107 0 0.707107 0" size="0.009 0.05"
                rgba="0.2 0.2 0.2 1" {_COL}/>
          <geom name="handle_post_left" type="capsule" pos="-0.05 -0.12 0" quat="0.707107 0.707107 0 0"
                size="0.009 0.03" rgba="0.2 0.2 0.2 1" {_COL}/>
          <geom name="handle_post_right" type="capsule" pos="0.05 -0.12 0" quat="0.707107 0.707107 0 0"
                size="0.009 0.03" rgba="0.2 0.2 0.2 1" {_COL}/>
        </body>
      </body>
    </body>
"""
# The pairs: (hand geom, drawer geom), as in Meta-World, where claws, pads and the hand mesh have
# contype = conaffinity = 1, as every `drawer_col` geom has; and (back wall, drawer geom).
FINGER_TOUCHES = ("drawer_front", "drawer_handle", "handle_post_left", "handle_post_right", "drawer_bottom",
                  "case_top", "case_bottom")
HAND_TOUCHES = ("drawer_front", "case_top")
WALL_TOUCHES = ("drawer_back", "drawer_bottom")
DRAWER_PAIRS = (
    scene.finger_pairs(*FINGER_TOUCHES)
    + tuple(("hand_box", geom) for geom in HAND_TOUCHES)
    + tuple(("wall_back", geom) for geom in WALL_TOUCHES)
)


class DrawerEnv(SawyerEnv):
    """The drawer scene and task vector that drawer-close and drawer-open share (only x varies)."""

    rand_low = (-0.1, 0.9, 0.0)
    rand_high = (0.1, 0.9, 0.0)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=DRAWER_BODIES, pairs=DRAWER_PAIRS)
