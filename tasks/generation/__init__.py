"""The work of ``python -m tasks.generate``, one job per module:

- :mod:`tasks.generation.config`: :class:`~tasks.generation.config.GenerateConfig`, one task's run (light: no
  ManiSkill);
- :mod:`tasks.generation.version`: the digest of the demonstrator code an episode was recorded with;
- :mod:`tasks.generation.episode`: :class:`~tasks.generation.episode.EpisodeGenerator`, one seed -> one committed
  episode or failure record;
- :mod:`tasks.generation.resume`: which seeds of a run are still to do, and what is reused;
- :mod:`tasks.generation.pool`: the seeds run in worker processes;
- :mod:`tasks.generation.summary`: the run's totals, read back from the records on disk;
- :mod:`tasks.generation.run`: :func:`~tasks.generation.run.generate`, the whole run of one task.
"""
