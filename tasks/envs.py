"""``import tasks.envs`` registers every task of the pack with ManiSkill's ``gym.make`` registry and its scripted
demonstrator with :mod:`tasks.solvers.registry`, as ``import mani_skill.envs`` does ManiSkill's own tasks.

    import gymnasium as gym
    import tasks.envs  # noqa: F401
    env = gym.make("ReopenDrawer-v1", obs_mode="rgb+depth+segmentation")

``import tasks`` alone imports nothing heavy (the task ids only), so the pack's command lines answer ``--help``
and bad input before ManiSkill loads.
"""
import tasks.colosseum.basketball_in_hoop  # noqa: F401
import tasks.colosseum.close_box  # noqa: F401
import tasks.colosseum.close_laptop_lid  # noqa: F401
import tasks.colosseum.empty_dishwasher  # noqa: F401
import tasks.colosseum.get_ice_from_fridge  # noqa: F401
import tasks.colosseum.hockey  # noqa: F401
import tasks.colosseum.insert_onto_square_peg  # noqa: F401
import tasks.colosseum.meat_on_grill  # noqa: F401
import tasks.colosseum.move_hanger  # noqa: F401
import tasks.colosseum.open_drawer  # noqa: F401
import tasks.colosseum.place_wine_at_rack_location  # noqa: F401
import tasks.colosseum.put_money_in_safe  # noqa: F401
import tasks.colosseum.reach_and_drag  # noqa: F401
import tasks.colosseum.scoop_with_spatula  # noqa: F401
import tasks.colosseum.setup_chess  # noqa: F401
import tasks.colosseum.slide_block_to_color_target  # noqa: F401
import tasks.colosseum.stack_cups  # noqa: F401
import tasks.colosseum.straighten_rope  # noqa: F401
import tasks.colosseum.turn_oven_on  # noqa: F401
import tasks.colosseum.wipe_desk  # noqa: F401
import tasks.memorybench.put_block_back  # noqa: F401
import tasks.memorybench.rearrange_block  # noqa: F401
import tasks.memorybench.reopen_drawer  # noqa: F401
import tasks.solvers  # noqa: F401  (the demonstrators)
