"""Alembic environment: the hub hands over an open connection (see ``robonet.hub.db.migrate``)."""

from alembic import context

from robonet.hub.db import Base

context.configure(connection=context.config.attributes["connection"], target_metadata=Base.metadata)
with context.begin_transaction():
    context.run_migrations()
