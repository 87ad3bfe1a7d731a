"""The results database's Alembic migrations, one script per schema revision (versions/),
applied by :func:`evobots.runs.db_schema.migrate` with no alembic.ini."""
