"""The SAM2Act paper's numbers on The Colosseum, transcribed from its LaTeX source ("SAM2Act: Integrating Visual
Foundation Model with A Memory Architecture for Robotic Manipulation"): one place for the tables and pictures that
set our numbers beside them. Percentages as printed (means of 3 evaluations; the standard deviations are left out).

- :data:`APPENDIX`: the appendix table "Full Results of SAM2Act for Various Perturbations on The Colosseum"
  (``appendix_tab:colosseum_full``): SAM2Act's success % per paper task and setting, ``None`` where it prints
  "–" (the factor does not apply to the task). Columns: :data:`APPENDIX_COLUMNS`.
- :data:`FACTOR_CHANGE`: the main text's table "The Colosseum results" (``tab:colosseum``; the .tex gives the
  per-factor comparison as this table, with numbers): the task-average success change % per perturbation,
  relative to no perturbation, of RVT-2 and SAM2Act (its two ablation rows are left out). Its 13 columns
  (:data:`COLUMNS`) are 12 factors and "All Perturbations"; friction and mass are not in it.
  :data:`AVERAGE_CHANGE`: its "Average" column, the mean over those 13 columns, ``all`` included (SAM2Act's -4.3:
  the mean of its 13 values is -4.298; RVT-2's -19.5: -19.35).

What the transcription shows (``tests/test_colosseum_result.py`` checks the first point on MO-Color and All, the
"Average" above, and the appendix constants against the .tex where it is at hand):

- The main table's SAM2Act MO-Color, RO-Color and All values are the relative change of the task-mean success
  over the tasks where the factor applies, ``100 (mean SR_factor - mean SR_none) / mean SR_none`` of the appendix
  table (-1.1, -0.9 against -0.7, -58.4 against -58.3), not the mean of per-task relative changes that
  ``eval.colosseum`` reports (move_hanger's 1.3 % baseline makes that one +145 % for MO-Color).
- Its other factor columns do not follow from the appendix table that way; several look shifted by one column
  (Light Color 4.5 against the appendix's Table Color 4.4, Table Texture -3.7 against Distractor -3.8).
- In both rows the Camera Pose value repeats the row's Average (-4.3, -19.5).
"""
from __future__ import annotations

APPENDIX_COLUMNS: tuple[str, ...] = (
    "none", "all", "mo_color", "ro_color", "mo_texture", "ro_texture", "mo_size", "ro_size", "light_color",
    "table_color", "table_texture", "distractor", "background_texture", "camera_pose",
)
"""The appendix table's columns as setting names (``tasks.perturbations.factors``): No Variations, All
Variations, then the factors in the table's order."""

APPENDIX: dict[str, tuple[float | None, ...]] = {  # paper task name -> success % per APPENDIX_COLUMNS
    "basketball_in_hoop": (100.0, 30.7, 97.3, 100.0, 97.3, None, 100.0,
                           86.7, 100.0, 100.0, 100.0, 94.7, 100.0, 100.0),
    "close_box": (89.3, 61.3, 85.3, None, None, None, 90.7, None, 90.7, 85.3, 81.3, 93.3, 97.3, 92.0),
    "close_laptop_lid": (96.0, 60.0, 100.0, None, None, None, 93.3, None, 94.7, 96.0, 84.0, 93.3, 96.0, 96.0),
    "empty_dishwasher": (0.0, 1.3, 0.0, 0.0, None, 0.0, 1.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "get_ice_from_fridge": (93.3, 41.3, 92.0, 93.3, 89.3, None, 84.0, 81.3, 85.3, 98.7, 94.7, 93.3, 89.3, 100.0),
    "hockey": (16.0, 0.0, 30.7, 14.7, None, 9.3, 18.7, 21.3, 29.3, 52.0, 26.7, 6.7, 21.3, 40.0),
    "meat_on_grill": (98.7, 34.7, 100.0, 100.0, None, None, 98.7, None, 62.7, 69.3, 76.0, 100.0, 98.7, 98.7),
    "move_hanger": (1.3, 12.0, 32.0, 0.0, None, None, None, None, 49.3, 64.0, 44.0, 36.0, 0.0, 37.3),
    "wipe_desk": (0.0, 0.0, 0.0, None, 0.0, None, 0.0, None, 0.0, 0.0, 0.0, 0.0, 1.3, 0.0),
    "open_drawer": (94.7, 70.7, 96.0, None, None, None, 92.0, None, 88.0, 88.0, 100.0, 85.3, 98.7, 90.7),
    "slide_block_to_target": (12.0, 29.3, 42.7, None, 25.3, None, None, None, 25.3, 40.0, 90.7, 49.3, 18.7, 24.0),
    "reach_and_drag": (65.3, 1.3, 54.7, 80.0, 51.7, 69.3, 52.0, 37.3, 76.0, 81.3, 70.7, 65.3, 70.7, 58.7),
    "put_money_in_safe": (74.7, 20.0, 54.7, 52.0, 37.3, 66.7, 69.3, None, 73.3, 69.3, 76.0, 77.3, 50.7, 45.3),
    "place_wine_at_rack_location": (98.7, 38.7, 81.3, 85.3, None, 96.0, 90.7,
                                    97.3, 86.7, 88.0, 97.3, 86.7, 92.0, 69.3),
    "insert_onto_square_peg": (88.0, 46.7, 60.0, 98.7, None, 69.3, 58.7, 61.3, 80.0, 82.7, 64.0, 58.7, 90.7, 82.7),
    "stack_cups": (89.3, 1.3, 88.0, None, 78.7, None, 53.3, None, 88.0, 61.3, 46.7, 73.3, 81.3, 84.0),
    "turn_oven_on": (96.0, 72.0, 92.0, None, None, None, 88.0, None, 89.3, 96.0, 98.7, 96.0, 96.0, 98.7),
    "straighten_rope": (78.7, 6.7, 65.3, None, 70.7, None, None, None, 84.0, 64.0, 61.3, 49.3, 90.7, 76.0),
    "setup_chess": (10.7, 0.0, 12.0, 18.7, 16.0, None, 26.7, None, 22.7, 34.7, 20.0, 22.7, 28.0, 26.7),
    "scoop_with_spatula": (92.0, 10.7, 96.0, 89.3, 88.0, 92.0, 94.7, 78.7, 78.7, 81.3, 76.0, 64.0, 96.0, 94.7),
}

ENV_ID_EXCEPTIONS: dict[str, str] = {"slide_block_to_target": "SlideBlockToColorTarget-v1"}  # RLBench's name


def env_id(paper_task: str) -> str:
    """The env id this project gives a task of the appendix table (implemented or not): its name in CamelCase with
    ``-v1`` (``close_box`` -> ``CloseBox-v1``), or :data:`ENV_ID_EXCEPTIONS`'."""
    return ENV_ID_EXCEPTIONS.get(paper_task) or "".join(w.capitalize() for w in paper_task.split("_")) + "-v1"


ENV_IDS: dict[str, str] = {name: env_id(name) for name in APPENDIX}
"""Every appendix task -> its env id (``tasks.COLOSSEUM_TASKS`` are some of them)."""

FACTOR_CHANGE: dict[str, dict[str, float]] = {  # tab:colosseum: task-average change %, per setting
    "sam2act": {"mo_color": -1.1, "ro_color": -0.7, "mo_texture": -3.3, "ro_texture": 24.72, "mo_size": -15.9,
                "ro_size": 0.9, "light_color": 4.5, "table_color": 1.1, "table_texture": -3.7, "distractor": 1.7,
                "background_texture": -1.5, "camera_pose": -4.3, "all": -58.3},
    "rvt2": {"mo_color": -20.7, "ro_color": -11.8, "mo_texture": -13.3, "ro_texture": -11.4, "mo_size": -13.2,
             "ro_size": -17.7, "light_color": -15.6, "table_color": -26.5, "table_texture": -14.6,
             "distractor": -4.9, "background_texture": -4.4, "camera_pose": -19.5, "all": -77.9},
}

COLUMNS: tuple[str, ...] = tuple(FACTOR_CHANGE["sam2act"])
"""tab:colosseum's 13 columns as setting names: 12 factors, then ``all``."""

AVERAGE_CHANGE: dict[str, float] = {"sam2act": -4.3, "rvt2": -19.5}
"""tab:colosseum's "Average" column: the mean over its 13 columns (the 12 factors and all)."""


def paper_success(task: str) -> dict[str, float] | None:
    """SAM2Act's success % per setting on the env id ``task`` in the appendix table (only the settings it prints),
    or None for a task the paper does not have."""
    name = next((paper for paper, env in ENV_IDS.items() if env == task), None)
    if name is None:
        return None
    return {s: v for s, v in zip(APPENDIX_COLUMNS, APPENDIX[name]) if v is not None}
