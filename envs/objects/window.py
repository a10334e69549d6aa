"""The sliding window that window-open and window-close share (docs/metaworld.md §2.9-2.10): its MJCF, sites and scene."""

from envs import scene
from envs.sawyer import SawyerEnv

HANDLE_OPEN_START = (-0.04, -0.095, 0.0)  # site `handleOpenStart` on the pane
HANDLE_CLOSE_START = (0.01, -0.095, 0.0)  # site `handleCloseStart` on the pane
PANE_TRAVEL = 0.2  # m, the range of `window_slide` ([0, 0.2])

# The window (`window`) is a fixture placed per task (its `body_pos`). In Meta-World only the hand's
# collision mesh touches the window under either scripted policy (measured: every contact is right_hand
# against the vertical handle bar), so the only pair is the hand's box against that bar (a capsule
# along z); the frame, both panes and the handle's arms are visual.
WINDOW_BODIES = f"""
    <body name="window" pos="-0.1 0.785 0.202">
      <body name="window_frame">
        <geom type="box" pos="-0.216 0 0" size="0.015 0.03 0.181" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0 -0.192" size="0.25 0.06 0.01" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0.216 0 0" size="0.015 0.03 0.181" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0 -0.166" size="0.201 0.03 0.015" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0 0.166" size="0.201 0.03 0.015" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <body name="windowb_a">
          <inertial pos="-0.086769 -0.018869 0" quat="0.731699 0.000001 -0.000001 0.681628" mass="0.637787"
                    diaginertia="0.009462 0.006212 0.00368"/>
          <joint name="window_slide" type="slide" axis="1 0 0" range="0 0.2" damping="2" armature="0.001"/>
          <geom type="capsule" pos="-0.014 -0.06 0.045" quat="0.707388 0.706825 0 0" size="0.008 0.035"
                rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>
          <geom type="capsule" pos="-0.014 -0.06 -0.045" quat="0.707388 0.706825 0 0" size="0.008 0.035"
                rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>
          <geom name="window_handle" type="capsule" pos="-0.014 -0.095 0" size="0.008 0.045" rgba="0.9 0.9 0.9 1"
                {scene.object_contact()}/>
          <geom type="box" pos="-0.104 -0.018 0" size="0.09 0.012 0.15" rgba="0.6 0.8 0.9 0.4" contype="0" conaffinity="0"/>
          <site name="handleOpenStart" pos="-0.04 -0.095 0" size="0.005"/>
          <site name="handleCloseStart" pos="0.01 -0.095 0" size="0.005"/>
        </body>
        <body name="windowb_b" pos="0.1 0.013 0">
          <geom type="box" pos="0 -0.005 0" size="0.09 0.012 0.15" rgba="0.6 0.8 0.9 0.4" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>
"""


class WindowEnv(SawyerEnv):
    """The window families' scene (the window and the hand-handle pair) and Meta-World's bounds for them."""

    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=WINDOW_BODIES, pairs=(("hand_box", "window_handle"),))
