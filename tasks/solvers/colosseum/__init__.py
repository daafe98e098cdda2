"""Scripted motion-planning demonstrators of The Colosseum suite (:mod:`tasks.colosseum`), one per task."""
from tasks.solvers.colosseum import meat_on_grill, open_drawer
from tasks.solvers.registry import register_demonstrator

register_demonstrator("OpenDrawer-v1")(open_drawer.solve)
register_demonstrator("MeatOnGrill-v1")(meat_on_grill.solve)
