"""The work of ``python -m tasks.export_lerobot``: demonstrations as a LeRobot dataset, format v3.0, one job per
module:

- :mod:`tasks.lerobot_dataset.layout`: the format's constants and where each file goes;
- :mod:`tasks.lerobot_dataset.plan`: which demos go in, in which order, at which stride;
- :mod:`tasks.lerobot_dataset.episodes`: one episode's frames, videos and data file;
- :mod:`tasks.lerobot_dataset.metadata`: ``meta/`` (tasks, episodes, stats, info);
- :mod:`tasks.lerobot_dataset.export`: the whole export, resumed where it was interrupted.
"""
