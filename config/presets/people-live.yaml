# people-live: the people preset for a live colour-only client on a laptop's two cores: GrabCut
# cuts each piece over 20 000 pixels at a smaller scale (the masker at 640x480 in 22-44 ms
# instead of 32-101). On the tuning sequences that costs 0.02-0.03 of the masks' IoU and
# nothing of their coverage; it is what keeps mapping at 5 Hz with skeletons at 15 Hz.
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
    refine_max_pixels: 20000
  free_space:
    enabled: true
