"""Training data: keyframe discovery and the on-disk demonstration format (writer, reader, MCAP export)."""
