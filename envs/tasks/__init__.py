"""The built-in task families: one module per Meta-World v3 family, each registering itself with `envs.register`.

Importing this package (as `import envs` does) registers them in this order, which is `envs.TASK_NAMES` and
so each family's `Task.family` index.
"""

from envs.tasks import (  # noqa: F401  (registration order = envs.TASK_NAMES)
    reach,
    push,
    sweep_into,
    handle_pull,
    drawer_close,
    pick_place,
    door_open,
    drawer_open,
    button_press,
    window_open,
    sweep,
    coffee_push,
    button_press_topdown,
    lever_pull,
    door_close,
    peg_insert_side,
    basketball,
    shelf_place,
    window_close,
    button_press_wall,
    button_press_topdown_wall,
    reach_wall,
    push_wall,
    handle_press,
    handle_press_side,
    handle_pull_side,
    push_back,
    plate_slide,
    plate_slide_side,
    plate_slide_back,
    plate_slide_back_side,
    stick_push,
    stick_pull,
    hammer,
    box_close,
    bin_picking,
)
