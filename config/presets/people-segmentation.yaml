# people-segmentation: people masked out by BlazePose's own per-person segmentation, plus the
# map's free space. Tighter around a real person than the people preset's selfie + GrabCut
# (which can take in the furniture a person sits on), but it misses people seen only in part
# (legs alone: a camera near the floor).
people_masks: skeletons
people:
  detector: movenet_blazepose
  masker:
    type: segmentation
    segmentation:
      model: blazepose
  free_space:
    enabled: true
