"""Alembic's environment for the results database: the migrations run on the connection
(and inside the transaction) that :func:`evobots.runs.db_schema.migrate` hands over."""

from __future__ import annotations

from alembic import context

connection = context.config.attributes["connection"]
context.configure(connection=connection, target_metadata=None)
with context.begin_transaction():
    context.run_migrations()
