"""owners: rows belong to an API key; Idempotency-Keys unique per owner;
error codes; pruned results

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-16 16:00:00
"""
from alembic import op
import sqlalchemy as sa


revision = '0003'
down_revision = '0002'
branch_labels = None
depends_on = None

# 0001 left the idempotency_key UNIQUE unnamed: PostgreSQL named it itself,
# SQLite's batch mode names it by this convention when it copies the table.
NAMING = {"uq": "uq_%(table_name)s_%(column_0_name)s"}
OLD_UNIQUE = {"postgresql": "simulations_idempotency_key_key", "sqlite": "uq_simulations_idempotency_key"}


def _owner():
    return sa.Column('owner', sa.String(length=64), server_default='', nullable=False)


def upgrade():
    dialect = op.get_bind().dialect.name
    for table in ('soundings', 'plans'):
        with op.batch_alter_table(table) as batch:
            batch.add_column(_owner())
            batch.create_index(f'ix_{table}_owner', ['owner'], unique=False)
    with op.batch_alter_table('simulations', naming_convention=NAMING) as batch:
        if dialect in OLD_UNIQUE:
            batch.drop_constraint(OLD_UNIQUE[dialect], type_='unique')
        batch.add_column(_owner())
        batch.add_column(sa.Column('error_code', sa.String(length=32), nullable=True))
        batch.add_column(sa.Column('pruned_at', sa.DateTime(timezone=True), nullable=True))
        batch.create_index('ix_simulations_owner', ['owner'], unique=False)
        batch.create_index('uq_simulations_owner_idempotency_key', ['owner', 'idempotency_key'], unique=True)


def downgrade():
    with op.batch_alter_table('simulations', naming_convention=NAMING) as batch:
        batch.drop_index('uq_simulations_owner_idempotency_key')
        batch.drop_index('ix_simulations_owner')
        batch.drop_column('pruned_at')
        batch.drop_column('error_code')
        batch.drop_column('owner')
        batch.create_unique_constraint('uq_simulations_idempotency_key', ['idempotency_key'])
    for table in ('plans', 'soundings'):
        with op.batch_alter_table(table) as batch:
            batch.drop_index(f'ix_{table}_owner')
            batch.drop_column('owner')
