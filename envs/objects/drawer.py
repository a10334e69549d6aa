"""The drawer that drawer-close and drawer-open share (docs/metaworld.md §2.5-2.6): its MJCF, pairs and task vector."""

from envs import scene
from envs.sawyer import SawyerEnv

# The drawer case (`drawer`) is a fixture placed per task (its `body_pos`). The fingers touch the drawer's front
# panel and the handle bar; the case, the drawer's other panels and the handle posts are visual (the
# slide's limits keep the drawer in its case).
DRAWER_BODIES = """
    <body name="drawer" pos="0 0.9 0">
      <body name="drawercase_link" pos="0 0 0.084">
        <geom type="box" pos="0 0 0.076" size="0.102 0.1 0.008" rgba="0.4 0.3 0.2 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="-0.11 0 0" size="0.008 0.1 0.084" rgba="0.4 0.3 0.2 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0.11 0 0" size="0.008 0.1 0.084" rgba="0.4 0.3 0.2 1" contype="0" conaffinity="0"/>
        <body name="drawer_link" pos="0 -0.01 0.006">
          <inertial pos="0 -0.061579 -0.002105" quat="0.505507 0.494411 -0.494431 0.505528" mass="0.38"
                    diaginertia="0.00392953 0.00274959 0.00170839"/>
          <joint name="goal_slidey" type="slide" axis="0 1 0" range="-0.16 0" damping="2" armature="0.001"/>
          <geom name="drawer_front" type="box" pos="0 -0.082 0.008" size="0.1 0.008 0.052" rgba="0.6 0.4 0.2 1"
                contype="0" conaffinity="0"/>
          <geom name="drawer_handle" type="capsule" pos="0 -0.15 0" quat="0.707107 0 0.707107 0" size="0.009 0.05"
                rgba="0.2 0.2 0.2 1" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>
"""


class DrawerEnv(SawyerEnv):
    """The drawer scene and task vector that drawer-close and drawer-open share (only x varies)."""

    rand_low = (-0.1, 0.9, 0.0)
    rand_high = (0.1, 0.9, 0.0)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)

    def scene_spec(self):
        # Closing pushes the front panel; opening hooks the handle bar with the rear finger.
        return scene.SceneSpec(
            name=self.name, bodies=DRAWER_BODIES, pairs=scene.finger_pairs("drawer_front", "drawer_handle")
        )
