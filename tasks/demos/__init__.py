"""Scripted demonstrations: the recorder, the demonstrator registry and the generation pipeline."""
from tasks.demos.recorder import DemoRecorder
from tasks.demos.registry import Demonstrator, get_demonstrator, register_demonstrator, registered_demonstrators

__all__ = ["DemoRecorder", "Demonstrator", "get_demonstrator", "register_demonstrator", "registered_demonstrators"]
