"""schedule_idempotency: POST /v1/schedules honours Idempotency-Key

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-24 13:00:00
"""
from alembic import op
import sqlalchemy as sa


revision = '0007'
down_revision = '0006'
branch_labels = None
depends_on = None


def upgrade():
    with op.batch_alter_table('schedules') as batch:
        batch.add_column(sa.Column('idempotency_key', sa.String(length=200), nullable=True))
        batch.add_column(sa.Column('request_hash', sa.String(length=64), nullable=True))
        batch.create_index('uq_schedules_owner_idempotency_key', ['owner', 'idempotency_key'], unique=True)


def downgrade():
    with op.batch_alter_table('schedules') as batch:
        batch.drop_index('uq_schedules_owner_idempotency_key')
        batch.drop_column('request_hash')
        batch.drop_column('idempotency_key')
