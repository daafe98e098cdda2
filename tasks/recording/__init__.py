"""Recording scripted demonstrations: the recorder around a state-only env and the camera renderer."""
from tasks.recording.recorder import DemoRecorder

__all__ = ["DemoRecorder"]
