"""batches: ensembles and studies as parent rows run by chunk jobs

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-14 20:30:00
"""
from alembic import op
import sqlalchemy as sa


revision = '0002'
down_revision = '0001'
branch_labels = None
depends_on = None


def upgrade():
    with op.batch_alter_table('simulations') as batch:
        batch.add_column(sa.Column('kind', sa.String(length=16), server_default='flight', nullable=False))
        batch.add_column(sa.Column('parent_id', sa.Integer(), nullable=True))
        batch.add_column(sa.Column('spec', sa.JSON(), nullable=True))
        batch.create_index('ix_simulations_kind', ['kind'], unique=False)
        batch.create_index('ix_simulations_parent_id', ['parent_id'], unique=False)
        batch.create_foreign_key('fk_simulations_parent_id', 'simulations', ['parent_id'], ['id'])
    with op.batch_alter_table('results') as batch:
        batch.add_column(sa.Column('summary', sa.JSON(), nullable=True))


def downgrade():
    with op.batch_alter_table('results') as batch:
        batch.drop_column('summary')
    with op.batch_alter_table('simulations') as batch:
        batch.drop_constraint('fk_simulations_parent_id', type_='foreignkey')
        batch.drop_index('ix_simulations_parent_id')
        batch.drop_index('ix_simulations_kind')
        batch.drop_column('spec')
        batch.drop_column('parent_id')
        batch.drop_column('kind')
