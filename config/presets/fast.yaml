# fast: the cheapest useful hybrid map: MoveNet skeletons alone, masked out by their bounding
# volumes, a coarser octree (every 4th pixel) and a 5 cm TSDF.
people_masks: skeletons
people:
  detector: movenet
maps:
  tsdf:
    voxel_size_m: 0.05
  octree:
    pixel_stride: 4
