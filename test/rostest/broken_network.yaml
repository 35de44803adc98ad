# The rostest's deliberately broken network (test/rostest/nodelet.test: random weights of the tiny
# preset, set by the launch file's `model` parameter). Its depth is published as the network made
# it: the camera-resolution steps (the sample correction, the fine detail) would pull even random
# weights towards the samples, and the self-check is to judge a broken network, not the pipeline's
# repair of it. Every other key keeps the nodelet's defaults (self-check on, warn after 5 frames).
pipeline:
  sample_correction:
    enabled: false
  fine_detail:
    enabled: false
