"""Scripted motion-planning demonstrators of the task pack, registered with :mod:`tasks.solvers.registry`."""
from tasks.solvers import reopen_drawer
from tasks.solvers.blocks import solve_put_block_back, solve_rearrange_block
from tasks.solvers.registry import register_demonstrator
import tasks.solvers.colosseum  # noqa: F401  (registers The Colosseum suite's demonstrators)

register_demonstrator("ReopenDrawer-v1")(reopen_drawer.solve)
register_demonstrator("PutBlockBack-v1")(solve_put_block_back)
register_demonstrator("RearrangeBlock-v1")(solve_rearrange_block)
