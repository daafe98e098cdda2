"""Scripted motion-planning demonstrators of The Colosseum suite (:mod:`tasks.colosseum`), one per task."""
from tasks.solvers.colosseum import basketball_in_hoop, hinged_lid, hockey, insert_peg, meat_on_grill, open_drawer, place_wine, reach_and_drag, slide_block, stack_cups, turn_oven_on
from tasks.solvers.registry import register_demonstrator

register_demonstrator("OpenDrawer-v1")(open_drawer.solve)
register_demonstrator("MeatOnGrill-v1")(meat_on_grill.solve)
register_demonstrator("CloseBox-v1")(hinged_lid.solve)
register_demonstrator("CloseLaptopLid-v1")(hinged_lid.solve)
register_demonstrator("BasketballInHoop-v1")(basketball_in_hoop.solve)
register_demonstrator("SlideBlockToColorTarget-v1")(slide_block.solve)
register_demonstrator("InsertOntoSquarePeg-v1")(insert_peg.solve)
register_demonstrator("TurnOvenOn-v1")(turn_oven_on.solve)
register_demonstrator("PlaceWineAtRackLocation-v1")(place_wine.solve)
register_demonstrator("StackCups-v1")(stack_cups.solve)
register_demonstrator("ReachAndDrag-v1")(reach_and_drag.solve)
register_demonstrator("Hockey-v1")(hockey.solve)
