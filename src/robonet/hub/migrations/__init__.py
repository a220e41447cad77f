"""Alembic migrations of the hub's index; :func:`robonet.hub.db.connect` applies them."""
