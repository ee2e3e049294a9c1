# monocular: a colour-only camera (a small drone, a phone) with known poses, as the paper's
# system: depth by multi-view stereo against keyframes, the paper's post-processing, and the
# people (MoveNet + BlazePose) masked out by their skeletons' bounding volumes, as the original.
depth: mvs
people_masks: skeletons
people:
  detector: movenet_blazepose
