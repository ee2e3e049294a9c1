# people-offline: `run` only. The people preset with two passes: a first pass over the sequence
# fuses the octree whose free space the second pass's masks read (the space seen free anywhere
# in the sequence, also later), and the second also masks the people the first found later.
# Twice the time; the best masks offline.
people_masks: skeletons
people:
  detector: movenet_blazepose
  masker:
    type: segmentation
    segmentation:
      model: selfie
      full_frame: true
    refine: grabcut
    refine_keep: depth_volumes
  free_space:
    enabled: true
  free_space_two_pass: true
