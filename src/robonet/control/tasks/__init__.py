"""Control tasks in the simulated lab, one file each, on the base of :mod:`.base`."""
