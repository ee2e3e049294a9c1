#include "hybridmap/people/segmentation_masker.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string_view>

#include "hybridmap/core/keypoint_set.h"

namespace hybridmap::people {
namespace {

constexpr int kSide = 256;  // both models' input and output size

// Crop pixel centre q maps to image pixel centre centre + s R (q - 127.5) (as BlazePose::Run).
cv::Mat CropToImage(const PersonRoi& roi) {
  const double s = roi.side_px / kSide;
  const double c = std::cos(roi.rotation_rad), n = std::sin(roi.rotation_rad);
  const double a = s * c, b = -s * n, d = s * n, e = s * c;
  return (cv::Mat_<double>(2, 3) << a, b, roi.centre_px.x() - (a + b) * 127.5, d, e,
          roi.centre_px.y() - (d + e) * 127.5);
}

}  // namespace

StatusOr<std::vector<SegmentationCrop>> SegmentationCrops(
    const PinholeCamera& camera, const Rigid3d& world_from_camera,
    const std::vector<Skeleton>& skeletons, const SegmentationMaskerOptions& options) {
  const Rigid3d camera_from_world = world_from_camera.Inverse();
  std::vector<SegmentationCrop> crops;
  for (const Skeleton& s : skeletons) {
    const KeypointSet& set = GetKeypointSet(s.keypoint_set);
    if (s.points_world.size() != static_cast<size_t>(set.size()) ||
        (!s.scores.empty() && s.scores.size() != s.points_world.size())) {
      return InvalidArgumentError(
          fmt::format("skeleton has {} keypoints and {} scores, its set {} has {}",
                      s.points_world.size(), s.scores.size(), set.name, set.size()));
    }
    // The projections of the keypoints in front of the camera: px (all), seen (confident).
    std::vector<std::optional<Eigen::Vector2d>> px(s.points_world.size()), seen(px.size());
    Eigen::AlignedBox2d box;
    int num_seen = 0;
    for (size_t k = 0; k < s.points_world.size(); ++k) {
      if (!s.points_world[k].allFinite()) continue;
      const Eigen::Vector3d p = camera_from_world * s.points_world[k];
      if (p.z() < 0.1) continue;
      px[k] = camera.Project(p);
      const bool confident = s.scores.empty() || s.scores[k] >= options.min_keypoint_score;
      if (confident) {
        seen[k] = px[k];
        ++num_seen;
      }
      if (confident || options.box_from_all_keypoints) box.extend(*px[k]);
    }
    if (num_seen < options.min_seen_keypoints || box.isEmpty()) continue;
    if (!options.box_from_all_keypoints) px = seen;
    const double margin = options.box_margin * box.sizes().maxCoeff();
    Box2d grown{box.min().x() - margin, box.min().y() - margin, box.max().x() + margin,
                box.max().y() + margin};
    // The whole person's square: MediaPipe's region with hips and shoulders (BlazePose's
    // training crops), else the box's square.
    PersonRoi body, box_square;
    box_square.centre_px =
        0.5 * Eigen::Vector2d(grown.min_x + grown.max_x, grown.min_y + grown.max_y);
    box_square.side_px = std::max(grown.width(), grown.height());
    body = box_square;
    auto point = [&](std::string_view name) -> std::optional<Eigen::Vector2d> {
      const int i = set.Find(name);
      return i < 0 ? std::nullopt : px[static_cast<size_t>(i)];
    };
    const auto lh = point("left_hip"), rh = point("right_hip"), ls = point("left_shoulder"),
               rs = point("right_shoulder");
    if (lh && rh && ls && rs) {
      const Eigen::Vector2d hip = 0.5 * (*lh + *rh), up = 0.5 * (*ls + *rs) - hip;
      double radius = 0.0;
      for (const auto& p : px) {
        if (p) radius = std::max(radius, (*p - hip).norm());
      }
      if (radius > 4.0 && up.norm() > 1.0) {
        body.centre_px = hip;
        body.side_px = 2.5 * 1.15 * radius;
        body.rotation_rad = std::atan2(up.x(), -up.y());
      }
    }
    // Clip the box to the image; the visible part's square.
    grown.min_x = std::max(grown.min_x, 0.0);
    grown.min_y = std::max(grown.min_y, 0.0);
    grown.max_x = std::min(grown.max_x, static_cast<double>(camera.width));
    grown.max_y = std::min(grown.max_y, static_cast<double>(camera.height));
    if (grown.Area() < 4.0) continue;
    PersonRoi visible;
    visible.centre_px = 0.5 * Eigen::Vector2d(grown.min_x + grown.max_x, grown.min_y + grown.max_y);
    visible.side_px = std::max(grown.width(), grown.height());
    if (!(body.side_px > 4.0) || !(box_square.side_px > 4.0)) continue;
    crops.push_back({grown, body, box_square, visible});
  }
  std::stable_sort(crops.begin(), crops.end(),
                   [](const auto& a, const auto& b) { return a.box_px.Area() > b.box_px.Area(); });
  if (crops.size() > static_cast<size_t>(options.max_people)) crops.resize(options.max_people);
  return crops;
}

StatusOr<std::unique_ptr<SegmentationMasker>> SegmentationMasker::Create(
    const SegmentationMaskerOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate());
  const std::filesystem::path dir =
      options.model_dir.empty() ? DefaultModelDir() : std::filesystem::path(options.model_dir);
  OnnxModelOptions runtime;
  runtime.intra_op_threads = options.threads;
  std::vector<Network> networks;
  for (const char* name : {"blazepose", "selfie"}) {
    if (options.model.find(name) == std::string::npos) continue;
    Network n;
    n.blazepose = std::string_view(name) == "blazepose";
    HM_ASSIGN_OR_RETURN(n.model, OnnxModel::Load(dir / (n.blazepose ? "blazepose-full.onnx"
                                                                    : "selfie-segmentation.onnx"),
                                                 runtime));
    const auto& in = n.model->inputs();
    const auto& out = n.model->outputs();
    n.output_index = out.size();
    for (size_t k = 0; k < out.size(); ++k) {
      if (out[k].name == "segmentation") n.output_index = k;
    }
    const std::vector<std::int64_t> want_in{1, kSide, kSide, 3};
    if (in.size() != 1 || in[0].type != TensorType::kFloat32 || in[0].shape != want_in ||
        n.output_index == out.size() ||
        out[n.output_index].shape != std::vector<std::int64_t>{1, kSide, kSide, 1}) {
      return InvalidArgumentError(n.model->path().string() +
                                  ": not the segmentation model of tools/models (want float "
                                  "[1,256,256,3] -> segmentation [1,256,256,1])");
    }
    networks.push_back(std::move(n));
  }
  return std::unique_ptr<SegmentationMasker>(new SegmentationMasker(options, std::move(networks)));
}

const PersonRoi& SegmentationMasker::Square(const Network& network,
                                            const SegmentationCrop& crop) const {
  if (options_.crop == "body") return network.blazepose ? crop.body : crop.box_square;
  if (options_.crop == "visible") return crop.visible;
  return network.blazepose ? crop.body : crop.visible;  // "auto": each model's best
}

StatusOr<Image<float>> SegmentationMasker::Probabilities(
    const Frame& frame, const std::vector<Skeleton>& skeletons) const {
  HM_RETURN_IF_ERROR(frame.color_camera.Validate().WithContext("segmentation masker"));
  const int w = frame.color_camera.width, h = frame.color_camera.height;
  if (frame.color.width() != w || frame.color.height() != h) {
    return InvalidArgumentError(
        fmt::format("segmentation masker: colour image {}x{} but its camera is {}x{}",
                    frame.color.width(), frame.color.height(), w, h));
  }
  HM_ASSIGN_OR_RETURN(
      std::vector<SegmentationCrop> crops,
      SegmentationCrops(frame.color_camera, frame.world_from_camera, skeletons, options_));
  if (options_.full_frame) {
    // The whole frame, letterboxed into the square: finds the people without a skeleton.
    SegmentationCrop all;
    all.box_px = {0.0, 0.0, static_cast<double>(w), static_cast<double>(h)};
    all.visible.centre_px = Eigen::Vector2d(0.5 * w - 0.5, 0.5 * h - 0.5);
    all.visible.side_px = std::max(w, h);
    all.body = all.box_square = all.visible;
    all.whole_frame = true;
    crops.push_back(all);
  }
  Image<float> prob(w, h, 0.0f);
  if (crops.empty()) return prob;
  const cv::Mat src(h, w, CV_8UC3, const_cast<Rgb8*>(frame.color.data()));
  cv::Mat dst(h, w, CV_32FC1, prob.data());
  std::vector<float> input(static_cast<size_t>(kSide) * kSide * 3);
  for (const SegmentationCrop& c : crops) {
    // The box's pixel rectangle [x0, x1) x [y0, y1): where this person's mask may lie.
    const int x0 = static_cast<int>(std::floor(c.box_px.min_x));
    const int y0 = static_cast<int>(std::floor(c.box_px.min_y));
    const int x1 = std::min(w, static_cast<int>(std::ceil(c.box_px.max_x)));
    const int y1 = std::min(h, static_cast<int>(std::ceil(c.box_px.max_y)));
    if (x1 <= x0 || y1 <= y0) continue;
    for (const Network& n : networks_) {
      // The whole frame goes to the selfie network alone when there is one (BlazePose wants
      // one person in its square).
      if (c.whole_frame && n.blazepose && networks_.size() > 1) continue;
      const cv::Mat to_image = CropToImage(Square(n, c));
      cv::Mat crop;
      cv::warpAffine(src, crop, to_image, cv::Size(kSide, kSide),
                     cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
      const std::uint8_t* bytes = crop.ptr<std::uint8_t>(0);  // continuous (freshly allocated)
      for (size_t i = 0; i < input.size(); ++i) input[i] = bytes[i] * (1.0f / 255.0f);
      const InputView view{TensorType::kFloat32, input.data(), {1, kSide, kSide, 3}};
      HM_ASSIGN_OR_RETURN(std::vector<FloatTensor> outputs, n.model->Run({&view, 1}));
      const std::vector<float>& seg = outputs[n.output_index].values;
      if (seg.size() != static_cast<size_t>(kSide) * kSide) {
        return InternalError(n.model->path().string() + ": unexpected segmentation size");
      }
      cv::Mat to_box = to_image.clone();
      to_box.at<double>(0, 2) -= x0;
      to_box.at<double>(1, 2) -= y0;
      const cv::Mat seg_mat(kSide, kSide, CV_32FC1, const_cast<float*>(seg.data()));
      cv::Mat pasted;
      cv::warpAffine(seg_mat, pasted, to_box, cv::Size(x1 - x0, y1 - y0), cv::INTER_LINEAR,
                     cv::BORDER_CONSTANT, cv::Scalar(0.0));
      cv::Mat roi = dst(cv::Rect(x0, y0, x1 - x0, y1 - y0));
      cv::max(roi, pasted, roi);
    }
  }
  return prob;
}

StatusOr<Mask> SegmentationMasker::MakeMask(const Frame& frame,
                                            const std::vector<Skeleton>& skeletons) const {
  HM_ASSIGN_OR_RETURN(const Image<float> prob, Probabilities(frame, skeletons));
  Mask mask(prob.width(), prob.height(), 0);
  const float t = static_cast<float>(options_.threshold);
  for (size_t i = 0; i < mask.size(); ++i) mask.data()[i] = prob.data()[i] >= t ? kMaskOn : 0;
  return mask;
}

}  // namespace hybridmap::people
