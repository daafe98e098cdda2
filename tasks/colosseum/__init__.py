"""The Colosseum (Pumacay et al., RSS 2024) task suite on ManiSkill3, registered with ManiSkill on import.

``TASKS`` lists the suite's env ids in the order of the SAM2Act paper's table "Full Results of SAM2Act for
Various Perturbations on The Colosseum".
"""
from tasks.colosseum.base import ColosseumEnv
from tasks.colosseum.basketball_in_hoop import BasketballInHoopEnv
from tasks.colosseum.close_box import CloseBoxEnv
from tasks.colosseum.close_laptop_lid import CloseLaptopLidEnv
from tasks.colosseum.hockey import HockeyEnv
from tasks.colosseum.insert_onto_square_peg import InsertOntoSquarePegEnv
from tasks.colosseum.meat_on_grill import MeatOnGrillEnv
from tasks.colosseum.open_drawer import OpenDrawerEnv
from tasks.colosseum.place_wine_at_rack_location import PlaceWineAtRackLocationEnv
from tasks.colosseum.reach_and_drag import ReachAndDragEnv
from tasks.colosseum.slide_block_to_color_target import SlideBlockToColorTargetEnv
from tasks.colosseum.stack_cups import StackCupsEnv
from tasks.colosseum.turn_oven_on import TurnOvenOnEnv

TASKS: tuple[str, ...] = (
    "BasketballInHoop-v1",
    "CloseBox-v1",
    "CloseLaptopLid-v1",
    "Hockey-v1",
    "MeatOnGrill-v1",
    "OpenDrawer-v1",
    "SlideBlockToColorTarget-v1",
    "ReachAndDrag-v1",
    "PlaceWineAtRackLocation-v1",
    "InsertOntoSquarePeg-v1",
    "StackCups-v1",
    "TurnOvenOn-v1",
)

__all__ = ["TASKS", "BasketballInHoopEnv", "CloseBoxEnv", "CloseLaptopLidEnv", "ColosseumEnv", "HockeyEnv", "InsertOntoSquarePegEnv", "OpenDrawerEnv", "PlaceWineAtRackLocationEnv", "ReachAndDragEnv", "SlideBlockToColorTargetEnv", "StackCupsEnv", "TurnOvenOnEnv"]
