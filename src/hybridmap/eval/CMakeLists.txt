hybridmap_module(eval
  SOURCES reconstruction.cc reconstruction_files.cc mask_metrics.cc mask_files.cc
          skeleton_metrics.cc skeleton_files.cc skeleton_evaluation.cc observed_points.cc
          trajectory.cc keypoint_metrics_2d.cc keypoint_files_2d.cc keypoint_evaluation_2d.cc
  DEPS hybridmap::io hybridmap::core nanoflann::nanoflann nlohmann_json::nlohmann_json)

hybridmap_test(eval_test
  SOURCES reconstruction_test.cc mask_metrics_test.cc skeleton_metrics_test.cc
          skeleton_files_test.cc skeleton_evaluation_test.cc observed_points_test.cc
          trajectory_test.cc keypoint_metrics_2d_test.cc keypoint_files_2d_test.cc
          keypoint_evaluation_2d_test.cc
  DEPS hybridmap::eval)
