# people: the hybrid map with people (what ./scripts/demo runs): MoveNet + BlazePose skeletons,
# tracked, bodies fitted; people masked out by the selfie segmentation (whole frame and around
# each person) refined by GrabCut around the depth inside their bounding volumes, plus the depth
# lying in space the map has seen free. Needs depth (sensor, or multi-view stereo).
# Add people.floor_known=true for gravity-aligned data (sim sequences); serve takes it from
# gravity-aligned clients.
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
