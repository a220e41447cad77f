"""Control policies, one file per task, on the contract of :mod:`.base`."""
