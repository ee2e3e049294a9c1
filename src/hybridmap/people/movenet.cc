#include "hybridmap/people/movenet.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <utility>

namespace hybridmap::people {
namespace {

constexpr int kMaxPeople = 6;
constexpr int kRowLength = 56;  // 17 x (y, x, score) + (ymin, xmin, ymax, xmax, score)

int RoundUp32(int v) { return std::max(32, (v + 31) / 32 * 32); }

}  // namespace

Status MoveNetOptions::Validate() const {
  if (input_long_side_px < 64 || input_long_side_px > 1024 || input_long_side_px % 32 != 0) {
    return InvalidArgumentError("input_long_side_px must be a multiple of 32 in [64, 1024], got " +
                                std::to_string(input_long_side_px));
  }
  if (!(min_person_score >= 0.0 && min_person_score <= 1.0)) {
    return InvalidArgumentError("min_person_score must be in [0, 1], got " +
                                std::to_string(min_person_score));
  }
  if (!(input_fill >= 0.3 && input_fill <= 1.0)) {
    return InvalidArgumentError("input_fill must be in [0.3, 1], got " +
                                std::to_string(input_fill));
  }
  return Status::Ok();
}

Letterbox Letterbox::For(int image_width, int image_height, int long_side_px, double fill) {
  Letterbox lb;
  const double scale = static_cast<double>(long_side_px) / std::max(image_width, image_height);
  lb.resized_width =
      std::clamp(static_cast<int>(std::lround(image_width * scale)), 1, long_side_px);
  lb.resized_height =
      std::clamp(static_cast<int>(std::lround(image_height * scale)), 1, long_side_px);
  lb.input_width = RoundUp32(lb.resized_width);
  lb.input_height = RoundUp32(lb.resized_height);
  if (fill < 1.0) {
    lb.resized_width = std::max(1, static_cast<int>(std::lround(lb.resized_width * fill)));
    lb.resized_height = std::max(1, static_cast<int>(std::lround(lb.resized_height * fill)));
  }
  lb.offset_x = (lb.input_width - lb.resized_width) / 2;
  lb.offset_y = (lb.input_height - lb.resized_height) / 2;
  return lb;
}

std::vector<std::int32_t> LetterboxRgbInt32(const ColorImage& image, const Letterbox& lb) {
  const cv::Mat src(image.height(), image.width(), CV_8UC3,
                    const_cast<Rgb8*>(image.data()));  // read only
  cv::Mat resized;
  const bool shrink = lb.resized_width < image.width();
  cv::resize(src, resized, cv::Size(lb.resized_width, lb.resized_height), 0, 0,
             shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  std::vector<std::int32_t> out(static_cast<size_t>(lb.input_width) * lb.input_height * 3, 0);
  for (int y = 0; y < lb.resized_height; ++y) {
    const std::uint8_t* row = resized.ptr<std::uint8_t>(y);
    std::int32_t* dst =
        out.data() + (static_cast<size_t>(y + lb.offset_y) * lb.input_width + lb.offset_x) * 3;
    for (int i = 0; i < lb.resized_width * 3; ++i) dst[i] = row[i];
  }
  return out;
}

struct MoveNetMultiPose::Cache {
  std::mutex mutex;
  std::map<std::pair<int, int>, std::unique_ptr<OnnxModel>> models;  // (width, height)
};

MoveNetMultiPose::MoveNetMultiPose(std::filesystem::path model_dir, const MoveNetOptions& options,
                                   const OnnxModelOptions& runtime)
    : model_dir_(std::move(model_dir)),
      options_(options),
      runtime_(runtime),
      cache_(std::make_unique<Cache>()) {}

MoveNetMultiPose::~MoveNetMultiPose() = default;

std::filesystem::path MoveNetMultiPose::ModelPath(int input_width, int input_height) const {
  return model_dir_ / ("movenet-multipose-" + std::to_string(input_height) + "x" +
                       std::to_string(input_width) + ".onnx");
}

StatusOr<std::unique_ptr<MoveNetMultiPose>> MoveNetMultiPose::Create(
    const std::filesystem::path& model_dir, const MoveNetOptions& options,
    const OnnxModelOptions& runtime) {
  HM_RETURN_IF_ERROR(options.Validate().WithContext("MoveNetOptions"));
  HM_RETURN_IF_ERROR(runtime.Validate().WithContext("OnnxModelOptions"));
  std::unique_ptr<MoveNetMultiPose> net(new MoveNetMultiPose(model_dir, options, runtime));
  const int side = options.input_long_side_px;
  HM_RETURN_IF_ERROR(net->ModelFor(side, side).status());
  return net;
}

StatusOr<const OnnxModel*> MoveNetMultiPose::ModelFor(int input_width, int input_height) const {
  std::lock_guard<std::mutex> lock(cache_->mutex);
  auto it = cache_->models.find({input_width, input_height});
  if (it != cache_->models.end()) return it->second.get();
  HM_ASSIGN_OR_RETURN(std::unique_ptr<OnnxModel> model,
                      OnnxModel::Load(ModelPath(input_width, input_height), runtime_));
  const auto& in = model->inputs();
  const auto& out = model->outputs();
  if (in.size() != 1 || in[0].type != TensorType::kInt32 || in[0].shape.size() != 4 ||
      out.size() != 1 || out[0].shape.size() != 3 || out[0].shape[2] != kRowLength) {
    return InvalidArgumentError(model->path().string() +
                                ": not a MoveNet MultiPose model (want int32 [1,H,W,3] -> "
                                "[1,6,56])");
  }
  const OnnxModel* raw = model.get();
  cache_->models.emplace(std::make_pair(input_width, input_height), std::move(model));
  return raw;
}

StatusOr<std::vector<Skeleton2d>> MoveNetMultiPose::Detect(const ColorImage& image) const {
  if (image.empty()) return InvalidArgumentError("MoveNet: empty image");
  const Letterbox lb = Letterbox::For(image.width(), image.height(), options_.input_long_side_px,
                                      options_.input_fill);
  HM_ASSIGN_OR_RETURN(const OnnxModel* model, ModelFor(lb.input_width, lb.input_height));
  const std::vector<std::int32_t> input = LetterboxRgbInt32(image, lb);
  const InputView view{TensorType::kInt32, input.data(), {1, lb.input_height, lb.input_width, 3}};
  HM_ASSIGN_OR_RETURN(std::vector<FloatTensor> outputs, model->Run({&view, 1}));
  const FloatTensor& rows = outputs[0];
  const int num_rows = static_cast<int>(rows.values.size() / kRowLength);
  std::vector<Skeleton2d> people;
  // Outputs are normalised to the network input: y by its height, x by its width.
  auto to_image = [&](double xn, double yn) {
    return lb.ToImage({xn * lb.input_width, yn * lb.input_height}, image.width(), image.height());
  };
  for (int r = 0; r < std::min(num_rows, kMaxPeople); ++r) {
    const float* row = rows.values.data() + static_cast<size_t>(r) * kRowLength;
    const float score = row[55];
    if (score < options_.min_person_score) continue;
    Skeleton2d person;
    person.keypoint_set = KeypointSetId::kCoco17;
    person.score = score;
    for (int k = 0; k < coco17::kCount; ++k) {
      person.points_px.push_back(to_image(row[3 * k + 1], row[3 * k]));
      person.scores.push_back(row[3 * k + 2]);
    }
    const Eigen::Vector2d min = to_image(row[52], row[51]);
    const Eigen::Vector2d max = to_image(row[54], row[53]);
    person.box_px = {std::clamp(min.x(), 0.0, double(image.width())),
                     std::clamp(min.y(), 0.0, double(image.height())),
                     std::clamp(max.x(), 0.0, double(image.width())),
                     std::clamp(max.y(), 0.0, double(image.height()))};
    people.push_back(std::move(person));
  }
  std::sort(people.begin(), people.end(),
            [](const Skeleton2d& a, const Skeleton2d& b) { return a.score > b.score; });
  return people;
}

}  // namespace hybridmap::people
