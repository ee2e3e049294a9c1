// Each converted model (tools/models/setup_models.sh) against TF.js's reference outputs on the
// same fixed input, run through OnnxModel. Label: model.
#include "hybridmap/people/onnx_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "hybridmap/people/model_testing.h"

namespace hybridmap::people {
namespace {

class ConvertedModelTest : public ::testing::TestWithParam<const char*> {};

TEST_P(ConvertedModelTest, MatchesTfjsReference) {
  const std::filesystem::path dir = DefaultModelDir();
  const std::filesystem::path model_path = dir / (std::string(GetParam()) + ".onnx");
  const std::filesystem::path ref = dir / (std::string(GetParam()) + ".ref");
  if (const std::string why = testing::MissingModel(model_path); !why.empty()) GTEST_SKIP() << why;
  if (const std::string why = testing::MissingModel(ref / "input.bin"); !why.empty()) {
    GTEST_SKIP() << why;
  }
  OnnxModelOptions options;
  options.intra_op_threads = 2;
  auto model = OnnxModel::Load(model_path, options);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  ASSERT_EQ((*model)->inputs().size(), 1u);
  const TensorInfo& in = (*model)->inputs()[0];
  InputView view{in.type, nullptr, in.shape};
  std::vector<float> f32;
  std::vector<std::int32_t> i32;
  size_t count = 1;
  for (std::int64_t d : in.shape) count *= static_cast<size_t>(d);
  if (in.type == TensorType::kFloat32) {
    f32 = testing::ReadRaw<float>(ref / "input.bin");
    ASSERT_EQ(f32.size(), count);
    view.data = f32.data();
  } else {
    i32 = testing::ReadRaw<std::int32_t>(ref / "input.bin");
    ASSERT_EQ(i32.size(), count);
    view.data = i32.data();
  }
  auto outputs = (*model)->Run({&view, 1});
  ASSERT_TRUE(outputs.ok()) << outputs.status().ToString();
  ASSERT_EQ(outputs->size(), (*model)->outputs().size());
  for (size_t k = 0; k < outputs->size(); ++k) {
    const std::vector<float> expected =
        testing::ReadRaw<float>(ref / ("output_" + std::to_string(k) + ".bin"));
    const std::vector<float>& got = (*outputs)[k].values;
    ASSERT_EQ(got.size(), expected.size()) << (*model)->outputs()[k].name;
    double max_error = 0.0;
    for (size_t i = 0; i < got.size(); ++i) {
      const double err = std::abs(double(got[i]) - expected[i]);
      max_error = std::max(max_error, err);
      ASSERT_LE(err, 1e-3 + 1e-3 * std::abs(expected[i]))
          << (*model)->outputs()[k].name << "[" << i << "]";
    }
    RecordProperty((*model)->outputs()[k].name + "_max_error", std::to_string(max_error));
  }
}

INSTANTIATE_TEST_SUITE_P(People, ConvertedModelTest,
                         ::testing::Values("movenet-multipose-256x256", "movenet-multipose-192x256",
                                           "movenet-multipose-160x256", "movenet-multipose-256x192",
                                           "movenet-multipose-256x160", "blazepose-full",
                                           "blazepose-full-landmarks", "blazepose-detector",
                                           "selfie-segmentation"),
                         [](const auto& info) {
                           std::string name = info.param;
                           for (char& c : name) c = std::isalnum(c) ? c : '_';
                           return name;
                         });

TEST(OnnxModelTest, WrongInputIsAnError) {
  const std::filesystem::path path = DefaultModelDir() / "movenet-multipose-256x256.onnx";
  if (const std::string why = testing::MissingModel(path); !why.empty()) GTEST_SKIP() << why;
  auto model = OnnxModel::Load(path);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  std::vector<float> data(256 * 256 * 3, 0.0f);
  const InputView wrong_type{TensorType::kFloat32, data.data(), {1, 256, 256, 3}};
  auto result = (*model)->Run({&wrong_type, 1});
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("int32 [1,256,256,3]"), std::string::npos)
      << result.status().ToString();
  EXPECT_FALSE((*model)->Run({}).ok());
}

}  // namespace
}  // namespace hybridmap::people
