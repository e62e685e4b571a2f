"""schedules: predictions on a timetable, their runs, webhook deliveries,
and the files ingested from the sounding drop folder

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-16 17:00:00
"""
from alembic import op
import sqlalchemy as sa


revision = '0004'
down_revision = '0003'
branch_labels = None
depends_on = None


def _owner():
    return sa.Column('owner', sa.String(length=64), server_default='', nullable=False)


def upgrade():
    op.create_table(
        'schedules',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('updated_at', sa.DateTime(timezone=True), nullable=False),
        _owner(),
        sa.Column('plan_id', sa.Integer(), nullable=True),
        sa.Column('scenario', sa.String(length=100), nullable=True),
        sa.Column('launch_offset_s', sa.Float(), nullable=False),
        sa.Column('launch_site', sa.JSON(), nullable=True),
        sa.Column('criteria', sa.JSON(), nullable=True),
        sa.Column('interval_s', sa.Integer(), nullable=True),
        sa.Column('cron', sa.String(length=100), nullable=True),
        sa.Column('sounding', sa.JSON(), nullable=True),
        sa.Column('thermal', sa.Boolean(), nullable=True),
        sa.Column('ensemble', sa.JSON(), nullable=True),
        sa.Column('webhook_url', sa.String(length=2000), nullable=True),
        sa.Column('notify', sa.String(length=16), nullable=False),
        sa.Column('active', sa.Boolean(), nullable=False),
        sa.Column('next_run_at', sa.DateTime(timezone=True), nullable=True),
        sa.Column('last_slot_at', sa.DateTime(timezone=True), nullable=True),
        sa.Column('version', sa.Integer(), nullable=False),
        sa.PrimaryKeyConstraint('id'),
    )
    op.create_index('ix_schedules_owner', 'schedules', ['owner'], unique=False)
    op.create_index('ix_schedules_next_run_at', 'schedules', ['next_run_at'], unique=False)
    with op.batch_alter_table('simulations') as batch:
        batch.add_column(sa.Column('schedule_id', sa.Integer(), nullable=True))
        batch.add_column(sa.Column('slot_at', sa.DateTime(timezone=True), nullable=True))
        batch.create_foreign_key('fk_simulations_schedule_id', 'schedules', ['schedule_id'], ['id'])
        batch.create_index('uq_simulations_schedule_slot', ['schedule_id', 'slot_at'], unique=True)
    op.create_table(
        'webhook_deliveries',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
        _owner(),
        sa.Column('schedule_id', sa.Integer(), nullable=False),
        sa.Column('simulation_id', sa.Integer(), nullable=False),
        sa.Column('url', sa.String(length=2000), nullable=False),
        sa.Column('body', sa.Text(), nullable=False),
        sa.Column('signed', sa.Boolean(), nullable=False),
        sa.Column('state', sa.String(length=16), nullable=False),
        sa.Column('attempts', sa.Integer(), nullable=False),
        sa.Column('next_attempt_at', sa.DateTime(timezone=True), nullable=True),
        sa.Column('delivered_at', sa.DateTime(timezone=True), nullable=True),
        sa.Column('last_status', sa.Integer(), nullable=True),
        sa.Column('last_error', sa.Text(), nullable=True),
        sa.Column('log', sa.JSON(), nullable=False),
        sa.ForeignKeyConstraint(['schedule_id'], ['schedules.id']),
        sa.ForeignKeyConstraint(['simulation_id'], ['simulations.id']),
        sa.PrimaryKeyConstraint('id'),
        sa.UniqueConstraint('simulation_id'),
    )
    op.create_index('ix_webhook_deliveries_owner', 'webhook_deliveries', ['owner'], unique=False)
    op.create_index('ix_webhook_deliveries_schedule_id', 'webhook_deliveries', ['schedule_id'], unique=False)
    op.create_index('ix_webhook_deliveries_state', 'webhook_deliveries', ['state'], unique=False)
    op.create_index('ix_webhook_deliveries_next_attempt_at', 'webhook_deliveries', ['next_attempt_at'], unique=False)
    op.create_table(
        'ingested_files',
        sa.Column('id', sa.Integer(), nullable=False),
        sa.Column('seen_at', sa.DateTime(timezone=True), nullable=False),
        sa.Column('name', sa.String(length=500), nullable=False),
        sa.Column('size', sa.BigInteger(), nullable=False),
        sa.Column('mtime_ns', sa.BigInteger(), nullable=False),
        sa.Column('sounding_id', sa.Integer(), nullable=True),
        sa.Column('error', sa.Text(), nullable=True),
        sa.ForeignKeyConstraint(['sounding_id'], ['soundings.id']),
        sa.PrimaryKeyConstraint('id'),
    )
    op.create_index('uq_ingested_files_name_size_mtime', 'ingested_files', ['name', 'size', 'mtime_ns'], unique=True)


def downgrade():
    op.drop_index('uq_ingested_files_name_size_mtime', table_name='ingested_files')
    op.drop_table('ingested_files')
    for name in ('next_attempt_at', 'state', 'schedule_id', 'owner'):
        op.drop_index(f'ix_webhook_deliveries_{name}', table_name='webhook_deliveries')
    op.drop_table('webhook_deliveries')
    with op.batch_alter_table('simulations') as batch:
        batch.drop_index('uq_simulations_schedule_slot')
        batch.drop_constraint('fk_simulations_schedule_id', type_='foreignkey')
        batch.drop_column('slot_at')
        batch.drop_column('schedule_id')
    op.drop_index('ix_schedules_next_run_at', table_name='schedules')
    op.drop_index('ix_schedules_owner', table_name='schedules')
    op.drop_table('schedules')
