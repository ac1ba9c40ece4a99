"""Observers of an episode: the rerun recording, the video, the progress line, and the adapters that
feed them one snapshot per control period (``adapters``)."""
