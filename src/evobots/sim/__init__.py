"""Engine-neutral body plans, terrains and sensors; engine backends live below."""
