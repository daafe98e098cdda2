"""Scripted motion-planning demonstrators of The Colosseum suite (:mod:`tasks.colosseum`), one per task."""
from tasks.solvers.colosseum import basketball_in_hoop, hinged_lid, hockey, insert_peg, meat_on_grill, open_drawer, place_wine, reach_and_drag, slide_block, stack_cups, turn_oven_on
from tasks.solvers.colosseum import empty_dishwasher, get_ice_from_fridge, setup_chess
from tasks.solvers.colosseum import move_hanger, put_money, scoop
from tasks.solvers.colosseum import wipe_desk
from tasks.solvers.colosseum import straighten_rope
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
register_demonstrator("GetIceFromFridge-v1")(get_ice_from_fridge.solve)
register_demonstrator("PutMoneyInSafe-v1")(put_money.solve)
register_demonstrator("ScoopWithSpatula-v1")(scoop.solve)
register_demonstrator("MoveHanger-v1")(move_hanger.solve)
register_demonstrator("WipeDesk-v1")(wipe_desk.solve)
register_demonstrator("StraightenRope-v1")(straighten_rope.solve)
register_demonstrator("EmptyDishwasher-v1")(empty_dishwasher.solve)
register_demonstrator("SetupChess-v1")(setup_chess.solve)
