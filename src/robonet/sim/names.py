"""The simulated lab's robots by name, importable without MuJoCo (the command line and the
demo list them before anything is simulated; tests check them against the registry)."""

ROBOT_NAMES = ("sawyer", "panda", "kuka", "baxter", "ur5e", "widowx")
