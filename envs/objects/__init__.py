"""Objects that several task families share: each module holds one object's MJCF and, where the tasks
share them, its contact geoms and the `SawyerEnv` base that places and observes it (task modules
subclass it; no task imports another)."""
