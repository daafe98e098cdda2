"""The Colosseum (Pumacay et al., RSS 2024) task suite on ManiSkill3, registered with ManiSkill on import.

``COLOSSEUM_TASKS`` lists the suite's env ids in the order of the SAM2Act paper's table "Full Results of SAM2Act for
Various Perturbations on The Colosseum" (defined in :mod:`sam2act_ms.data.task_ids`).
"""
from sam2act_ms.data.task_ids import COLOSSEUM_TASKS
from tasks.colosseum.base import ColosseumEnv
from tasks.colosseum.basketball_in_hoop import BasketballInHoopEnv
from tasks.colosseum.close_box import CloseBoxEnv
from tasks.colosseum.close_laptop_lid import CloseLaptopLidEnv
from tasks.colosseum.empty_dishwasher import EmptyDishwasherEnv
from tasks.colosseum.get_ice_from_fridge import GetIceFromFridgeEnv
from tasks.colosseum.setup_chess import SetupChessEnv
from tasks.colosseum.hockey import HockeyEnv
from tasks.colosseum.insert_onto_square_peg import InsertOntoSquarePegEnv
from tasks.colosseum.meat_on_grill import MeatOnGrillEnv
from tasks.colosseum.move_hanger import MoveHangerEnv
from tasks.colosseum.open_drawer import OpenDrawerEnv
from tasks.colosseum.place_wine_at_rack_location import PlaceWineAtRackLocationEnv
from tasks.colosseum.put_money_in_safe import PutMoneyInSafeEnv
from tasks.colosseum.reach_and_drag import ReachAndDragEnv
from tasks.colosseum.scoop_with_spatula import ScoopWithSpatulaEnv
from tasks.colosseum.slide_block_to_color_target import SlideBlockToColorTargetEnv
from tasks.colosseum.stack_cups import StackCupsEnv
from tasks.colosseum.straighten_rope import StraightenRopeEnv
from tasks.colosseum.turn_oven_on import TurnOvenOnEnv
from tasks.colosseum.wipe_desk import WipeDeskEnv

__all__ = ["COLOSSEUM_TASKS", "BasketballInHoopEnv", "CloseBoxEnv", "CloseLaptopLidEnv", "ColosseumEnv", "EmptyDishwasherEnv", "GetIceFromFridgeEnv", "HockeyEnv", "InsertOntoSquarePegEnv", "MoveHangerEnv", "OpenDrawerEnv", "PlaceWineAtRackLocationEnv", "PutMoneyInSafeEnv", "ReachAndDragEnv", "ScoopWithSpatulaEnv", "SetupChessEnv", "SlideBlockToColorTargetEnv", "StackCupsEnv", "StraightenRopeEnv", "TurnOvenOnEnv", "WipeDeskEnv"]
