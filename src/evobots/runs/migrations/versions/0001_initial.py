"""The results database as evobots made it before its schema had versions: sweeps, runs
(with config_sha256 and pid), generations and champions.

Revision ID: 0001
Revises:
Create Date: 2026-12-18
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

#: history.csv's columns after ``generation``, as this revision stores them.
HISTORY = ("evaluations", "best", "mean", "min", "std", "diversity", "best_ever", "wall_s")


def upgrade() -> None:
    op.create_table(
        "sweeps",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("uuid", sa.String(36), nullable=False, unique=True),
        sa.Column("name", sa.String(255), nullable=False),
        sa.Column("description", sa.Text, nullable=False),
        sa.Column("source", sa.Text, nullable=False),
        sa.Column("spec", sa.Text, nullable=False),
        sa.Column("base", sa.Text, nullable=False),
        sa.Column("metrics", sa.Text, nullable=False),
        sa.Column("out", sa.Text, nullable=False),
        sa.Column("host", sa.String(255), nullable=False),
        sa.Column("created", sa.Float, nullable=False),
        sa.Column("updated", sa.Float, nullable=False),
    )
    op.create_table(
        "runs",
        sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
        sa.Column("sweep_id", sa.Integer, sa.ForeignKey("sweeps.id", ondelete="CASCADE"),
                  nullable=False),
        sa.Column("name", sa.String(255), nullable=False),
        sa.Column("cell", sa.Text, nullable=False),
        sa.Column("params", sa.Text, nullable=False),
        sa.Column("labels", sa.Text, nullable=False),
        sa.Column("seed", sa.Integer, nullable=False),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("error", sa.Text),
        sa.Column("started", sa.Float),
        sa.Column("finished", sa.Float),
        sa.Column("heartbeat", sa.Float),
        sa.Column("host", sa.String(255)),
        sa.Column("best_fitness", sa.Float),
        sa.Column("evaluations", sa.BigInteger),
        sa.Column("generations", sa.Integer),
        sa.Column("evaluations_to_success", sa.BigInteger),
        sa.Column("wall_s", sa.Float),
        sa.Column("note", sa.Text),
        sa.Column("config_sha256", sa.String(64)),
        sa.Column("pid", sa.Integer),
        sa.UniqueConstraint("sweep_id", "name", name="runs_sweep_name"),
    )
    op.create_index("runs_sweep_status", "runs", ["sweep_id", "status"])
    op.create_table(
        "generations",
        sa.Column("run_id", sa.Integer, sa.ForeignKey("runs.id", ondelete="CASCADE"),
                  primary_key=True),
        sa.Column("generation", sa.Integer, primary_key=True, autoincrement=False),
        *(sa.Column(c, sa.BigInteger if c == "evaluations" else sa.Float) for c in HISTORY),
    )
    op.create_table(
        "champions",
        sa.Column("run_id", sa.Integer, sa.ForeignKey("runs.id", ondelete="CASCADE"),
                  primary_key=True, autoincrement=False),
        sa.Column("genome", sa.Text, nullable=False),
        sa.Column("fitness", sa.Float),
        sa.Column("labels", sa.Text, nullable=False),
        sa.Column("generation", sa.Integer),
    )


def downgrade() -> None:
    for table in ("champions", "generations", "runs", "sweeps"):
        op.drop_table(table)
