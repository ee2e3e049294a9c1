#include "hybridmap/io/camera_calibration.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {

// The calibrations of config/cameras/*.yaml, compiled in (io/CMakeLists.txt).
const std::vector<std::pair<std::string, std::string>>& CameraPresetTexts();

namespace {

using io_internal::Quoted;

// A number at `key` of `node`; nullopt when absent.
StatusOr<std::optional<double>> Number(const YAML::Node& node, const std::string& key,
                                       const std::string& where) {
  const YAML::Node v = node[key];
  if (!v) return std::optional<double>();
  try {
    return std::optional<double>(v.as<double>());
  } catch (const YAML::Exception&) {
    return InvalidArgumentError(fmt::format("{}: field '{}' must be a number", where, key));
  }
}

// The `data` list of a matrix node (ROS: {rows, cols, data}; OpenCV: !!opencv-matrix).
StatusOr<std::vector<double>> MatrixData(const YAML::Node& node, const std::string& key,
                                         const std::string& where) {
  const YAML::Node m = node[key];
  const YAML::Node data = m && m.IsMap() ? m["data"] : m;
  if (!data || !data.IsSequence())
    return InvalidArgumentError(fmt::format("{}: field '{}' must hold a 'data' list", where, key));
  std::vector<double> values;
  try {
    for (const YAML::Node& v : data) values.push_back(v.as<double>());
  } catch (const YAML::Exception&) {
    return InvalidArgumentError(fmt::format("{}: '{}.data' must hold numbers", where, key));
  }
  return values;
}

StatusOr<CameraCalibration> ParseCalibration(const std::string& text, const std::string& where) {
  // OpenCV's FileStorage writes a "%YAML:1.0" directive YAML 1.2 parsers refuse.
  std::string yaml = text;
  if (yaml.rfind("%YAML:", 0) == 0) yaml = yaml.substr(yaml.find('\n') + 1);
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    return InvalidArgumentError(fmt::format("{}: not YAML: {}", where, e.what()));
  }
  if (!root.IsMap()) return InvalidArgumentError(where + ": not a YAML mapping");
  CameraCalibration c;
  c.source = where;
  if (root["camera_matrix"]) {
    // ROS camera_info / OpenCV calibration.
    HM_ASSIGN_OR_RETURN(const std::vector<double> k, MatrixData(root, "camera_matrix", where));
    if (k.size() != 9)
      return InvalidArgumentError(
          fmt::format("{}: camera_matrix has {} numbers, expected 9", where, k.size()));
    HM_ASSIGN_OR_RETURN(const auto w, Number(root, "image_width", where));
    HM_ASSIGN_OR_RETURN(const auto h, Number(root, "image_height", where));
    if (!w || !h)
      return InvalidArgumentError(where + ": fields 'image_width' and 'image_height' are needed");
    c.camera.width = static_cast<int>(*w);
    c.camera.height = static_cast<int>(*h);
    c.camera.fx = k[0];
    c.camera.fy = k[4];
    c.camera.cx = k[2];
    c.camera.cy = k[5];
    std::string model = "plumb_bob";
    if (root["distortion_model"]) model = root["distortion_model"].as<std::string>();
    if (model != "plumb_bob" && model != "radtan" && model != "rational_polynomial" &&
        model != "none") {
      return InvalidArgumentError(fmt::format(
          "{}: distortion_model '{}' is not supported (plumb_bob, radtan or none)", where, model));
    }
    if (model != "none" && root["distortion_coefficients"]) {
      HM_ASSIGN_OR_RETURN(const std::vector<double> d,
                          MatrixData(root, "distortion_coefficients", where));
      if (d.size() < 4 || (d.size() > 5 && model != "rational_polynomial"))
        return InvalidArgumentError(fmt::format(
            "{}: distortion_coefficients has {} numbers, expected 4 or 5 (k1 k2 p1 p2 [k3])", where,
            d.size()));
      if (d.size() > 5) {
        for (size_t i = 5; i < d.size(); ++i) {
          if (d[i] != 0)
            return InvalidArgumentError(where + ": rational_polynomial's k4..k6 are not supported");
        }
      }
      c.k1 = d[0], c.k2 = d[1], c.p1 = d[2], c.p2 = d[3], c.k3 = d.size() > 4 ? d[4] : 0.0;
    }
  } else {
    // ORB-SLAM (Camera.) and ORB-SLAM3 (Camera1.) settings.
    const std::string prefix = root["Camera1.fx"] ? "Camera1." : "Camera.";
    if (!root[prefix + "fx"]) {
      return InvalidArgumentError(
          where + ": no camera found: expected ROS/OpenCV's camera_matrix or ORB-SLAM's Camera.fx");
    }
    double* fields[] = {&c.camera.fx, &c.camera.fy, &c.camera.cx, &c.camera.cy};
    const char* names[] = {"fx", "fy", "cx", "cy"};
    for (int i = 0; i < 4; ++i) {
      HM_ASSIGN_OR_RETURN(const auto v, Number(root, prefix + names[i], where));
      if (!v)
        return InvalidArgumentError(
            fmt::format("{}: field '{}{}' is missing", where, prefix, names[i]));
      *fields[i] = *v;
    }
    double* distortion[] = {&c.k1, &c.k2, &c.p1, &c.p2, &c.k3};
    const char* distortion_names[] = {"k1", "k2", "p1", "p2", "k3"};
    for (int i = 0; i < 5; ++i) {
      HM_ASSIGN_OR_RETURN(const auto v, Number(root, prefix + distortion_names[i], where));
      if (v) *distortion[i] = *v;
    }
    for (const auto& [wk, hk] : {std::pair<std::string, std::string>("width", "height"),
                                 std::pair<std::string, std::string>("w", "h")}) {
      HM_ASSIGN_OR_RETURN(const auto w, Number(root, prefix + wk, where));
      HM_ASSIGN_OR_RETURN(const auto h, Number(root, prefix + hk, where));
      if (w && h) {
        c.camera.width = static_cast<int>(*w);
        c.camera.height = static_cast<int>(*h);
      }
    }
    if (c.camera.width == 0) {
      return InvalidArgumentError(fmt::format(
          "{}: the image size is missing ({}width and {}height)", where, prefix, prefix));
    }
  }
  HM_RETURN_IF_ERROR(c.Validate());
  return c;
}

}  // namespace

Status CameraCalibration::Validate() const {
  if (Status s = camera.Validate(); !s.ok()) return s.WithContext("calibration " + source);
  for (const double d : {k1, k2, p1, p2, k3}) {
    if (!std::isfinite(d) || std::abs(d) > 100)
      return InvalidArgumentError(
          fmt::format("calibration {}: distortion coefficient {} is not plausible", source, d));
  }
  return Status::Ok();
}

Status CameraCalibration::CheckImageSize(int width, int height, std::string_view what) const {
  if (width == camera.width && height == camera.height) return Status::Ok();
  return InvalidArgumentError(fmt::format(
      "{} is {}x{}, but the calibration {} is for {}x{} (a calibration of another camera or "
      "resolution?)",
      what, width, height, source, camera.width, camera.height));
}

StatusOr<CameraCalibration> ReadCameraCalibration(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const std::string text, io_internal::ReadTextFile(path));
  return ParseCalibration(text, Quoted(path));
}

std::vector<std::string> CameraPresetNames() {
  std::vector<std::string> names;
  for (const auto& [name, text] : CameraPresetTexts()) names.push_back(name);
  return names;
}

StatusOr<CameraCalibration> LoadCameraCalibration(const std::string& name_or_path) {
  for (const auto& [name, text] : CameraPresetTexts()) {
    if (name == name_or_path) return ParseCalibration(text, "preset '" + name + "'");
  }
  std::error_code ec;
  if (!std::filesystem::exists(name_or_path, ec)) {
    std::string names;
    for (const std::string& n : CameraPresetNames()) names += (names.empty() ? "" : ", ") + n;
    return NotFoundError(fmt::format(
        "calibration '{}' is neither a file nor a preset (presets: {})", name_or_path, names));
  }
  return ReadCameraCalibration(name_or_path);
}

Status WriteCameraCalibration(const std::filesystem::path& path, const CameraCalibration& c) {
  const PinholeCamera& k = c.camera;
  const std::string text = fmt::format(
      "image_width: {}\nimage_height: {}\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
      "  data: [{:.17g}, 0, {:.17g}, 0, {:.17g}, {:.17g}, 0, 0, 1]\n"
      "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n"
      "  data: [{:.17g}, {:.17g}, {:.17g}, {:.17g}, {:.17g}]\n",
      k.width, k.height, k.fx, k.cx, k.fy, k.cy, c.k1, c.k2, c.p1, c.p2, c.k3);
  return WriteFileAtomic(path, text);
}

StatusOr<Undistorter> Undistorter::Make(const CameraCalibration& calibration) {
  HM_RETURN_IF_ERROR(calibration.Validate());
  Undistorter u;
  u.calibration_ = calibration;
  u.camera_ = calibration.camera;
  if (!calibration.HasDistortion()) return u;
  const cv::Size size(calibration.camera.width, calibration.camera.height);
  cv::Mat k = (cv::Mat_<double>(3, 3) << calibration.camera.fx, 0, calibration.camera.cx, 0,
               calibration.camera.fy, calibration.camera.cy, 0, 0, 1);
  cv::Mat d = (cv::Mat_<double>(1, 5) << calibration.k1, calibration.k2, calibration.p1,
               calibration.p2, calibration.k3);
  cv::Mat new_k;
  cv::Mat map_x, map_y;
  try {
    new_k = cv::getOptimalNewCameraMatrix(k, d, size, 0.0, size);
    cv::initUndistortRectifyMap(k, d, cv::Mat(), new_k, size, CV_32FC1, map_x, map_y);
  } catch (const cv::Exception& e) {
    return InvalidArgumentError("calibration " + calibration.source + ": " + e.what());
  }
  u.camera_.fx = new_k.at<double>(0, 0);
  u.camera_.fy = new_k.at<double>(1, 1);
  u.camera_.cx = new_k.at<double>(0, 2);
  u.camera_.cy = new_k.at<double>(1, 2);
  u.map_x_.assign(map_x.begin<float>(), map_x.end<float>());
  u.map_y_.assign(map_y.begin<float>(), map_y.end<float>());
  return u;
}

StatusOr<ColorImage> Undistorter::Apply(const ColorImage& image) const {
  HM_RETURN_IF_ERROR(calibration_.CheckImageSize(image.width(), image.height(), "the image"));
  if (map_x_.empty()) return image;
  const cv::Mat in(image.height(), image.width(), CV_8UC3, const_cast<Rgb8*>(image.data()));
  const cv::Mat map_x(image.height(), image.width(), CV_32FC1, const_cast<float*>(map_x_.data()));
  const cv::Mat map_y(image.height(), image.width(), CV_32FC1, const_cast<float*>(map_y_.data()));
  ColorImage out(image.width(), image.height());
  cv::Mat out_mat(out.height(), out.width(), CV_8UC3, out.data());
  cv::remap(in, out_mat, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

}  // namespace hybridmap
