// The body model loaders: MPFB2 (data/body-model) and SMPL .npz (the synthetic fixtures of
// tests/fixtures/smpl, made by tools/make_smpl_fixture.py), and the .npy / .npz reader's errors.
#include "hybridmap/io/body_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "hybridmap/io/io_test_util.h"
#include "hybridmap/io/npz.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

fs::path Fixture(const std::string& name) {
  return testing::SourceDir() / "tests/fixtures/smpl" / name;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(BodyModelTest, LoadsTheMpfb2Body) {
  auto model = LoadBodyModel(testing::SourceDir() / "data/body-model");
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  EXPECT_EQ(model->kind, BodyModelKind::kMpfb2);
  EXPECT_EQ(model->joints.size(), 31u);
  EXPECT_EQ(model->joints[0].parent, -1);
  for (size_t j = 1; j < model->joints.size(); ++j) {
    EXPECT_GE(model->joints[j].parent, 0);
    EXPECT_LT(model->joints[j].parent, static_cast<int>(j));
  }
  EXPECT_EQ(model->influences.size(), model->mesh_vertices.size());
  for (const SkinInfluence& inf : model->influences) {
    EXPECT_NEAR(inf.weight[0] + inf.weight[1] + inf.weight[2] + inf.weight[3], 1.0f, 1e-5f);
  }
  EXPECT_EQ(model->shapes.size(), 6u);
  EXPECT_GE(model->ShapeIndex("male-young-averagemuscle-averageweight-maxheight"), 0);
  // SMPL-24 joints: a standing A-pose, head above neck above pelvis above knees, left at +x.
  auto joint = [&](int k) {
    const BodyModel::JointRef& r = model->smpl24[static_cast<size_t>(k)];
    const BodyJoint& j = model->joints[static_cast<size_t>(r.joint)];
    return r.tail ? j.tail_rest : j.head_rest;
  };
  EXPECT_GT(joint(15).y(), joint(12).y());
  EXPECT_GT(joint(12).y(), joint(0).y());
  EXPECT_GT(joint(0).y(), joint(4).y());
  EXPECT_GT(joint(16).x(), 0.1);                         // left shoulder
  EXPECT_LT(joint(17).x(), -0.1);                        // right shoulder
  EXPECT_GT((joint(22) - joint(20)).norm(), 0.02);       // the hand is beyond the wrist
  EXPECT_NEAR(joint(0).y() - joint(7).y(), 0.85, 0.15);  // pelvis above the ankle
  auto missing = LoadMpfb2BodyModel("/nonexistent/body");
  EXPECT_NE(missing.status().message().find("/nonexistent/body/base.obj"), std::string::npos);
}

TEST(BodyModelTest, LoadsAnSmplNpzStoredOrDeflated) {
  auto stored = LoadBodyModel(Fixture("tiny_smpl.npz"));
  ASSERT_TRUE(stored.ok()) << stored.status().ToString();
  auto deflated = LoadSmplNpz(Fixture("tiny_smpl_compressed.npz"));
  ASSERT_TRUE(deflated.ok()) << deflated.status().ToString();
  for (const BodyModel* m : {&*stored, &*deflated}) {
    EXPECT_EQ(m->kind, BodyModelKind::kSmpl);
    EXPECT_EQ(m->vertices.size(), 376u);
    EXPECT_EQ(m->mesh_vertices.size(), 376u);
    EXPECT_EQ(m->triangles.size(), 564u);
    ASSERT_EQ(m->joints.size(), 24u);
    EXPECT_EQ(m->joints[0].parent, -1);
    EXPECT_EQ(m->joints[12].parent, 9);   // neck <- spine3
    EXPECT_EQ(m->joints[16].parent, 13);  // left shoulder <- left collar
    EXPECT_EQ(m->joints[18].name, "left_elbow");
    // J_regressor: the mean of the joint's cube, which the fixture centred on the joint.
    EXPECT_LT((m->joints[18].head_rest - Eigen::Vector3d(0.44, 1.40, -0.02)).norm(), 1e-6);
    // Tails: the main child; leaves extend by half the parent bone.
    EXPECT_LT((m->joints[0].tail_rest - m->joints[3].head_rest).norm(), 1e-9);
    EXPECT_LT((m->joints[9].tail_rest - m->joints[12].head_rest).norm(), 1e-9);
    EXPECT_LT((m->joints[22].tail_rest - Eigen::Vector3d(0.82, 1.40, 0.0)).norm(), 1e-6);
    EXPECT_EQ(m->shapes.size(), 4u);
    EXPECT_EQ(m->smpl24[5].joint, 5);
    for (const SkinInfluence& inf : m->influences) {
      EXPECT_NEAR(inf.weight[0] + inf.weight[1] + inf.weight[2] + inf.weight[3], 1.0f, 1e-6f);
    }
  }
  for (size_t i = 0; i < stored->vertices.size(); ++i)
    ASSERT_EQ(stored->vertices[i], deflated->vertices[i]);
  // Shape direction 2 raises the head by 1 cm per unit.
  const ShapeDirection& beta2 = stored->shapes[2];
  const int head_vertex = stored->joints[15].head.vertices[0];
  EXPECT_NEAR(beta2.offset[static_cast<size_t>(head_vertex)].y(), 0.01f, 1e-6f);
}

TEST(BodyModelTest, SmplNpzErrorsNameTheFileKeyAndReason) {
  struct Case {
    const char* file;
    const char* key;
    const char* reason;
  };
  for (const Case& c : {Case{"bad_fortran.npz", "v_template", "Fortran order"},
                        Case{"bad_big_endian.npz", "v_template", "big-endian"},
                        Case{"bad_dtype.npz", "v_template", "unknown dtype '<c16'"},
                        Case{"bad_pickled_regressor.npz", "J_regressor", "scipy sparse"},
                        Case{"bad_missing_f.npz", "f", "no such array"},
                        Case{"bad_truncated_array.npz", "v_template", "truncated"},
                        Case{"no_such_file.npz", "", "cannot open"}}) {
    auto m = LoadSmplNpz(Fixture(c.file));
    ASSERT_FALSE(m.ok()) << c.file;
    const std::string msg = m.status().message();
    EXPECT_NE(msg.find(c.file), std::string::npos) << msg;
    EXPECT_NE(msg.find(std::string("key '") + c.key + "'"), c.key[0] ? std::string::npos : 0)
        << msg;
    EXPECT_NE(msg.find(c.reason), std::string::npos) << msg;
  }
}

TEST(BodyModelTest, TruncatedOrCorruptNpzIsAnErrorNotACrash) {
  testing::TempDir dir;
  const std::string good = ReadAll(Fixture("tiny_smpl.npz"));
  for (size_t size :
       {size_t{0}, size_t{10}, size_t{100}, good.size() / 2, good.size() - 30, good.size() - 1}) {
    const fs::path p = dir / "cut.npz";
    testing::WriteFile(p, good.substr(0, size));
    auto m = LoadSmplNpz(p);
    EXPECT_FALSE(m.ok()) << size;
    EXPECT_NE(m.status().message().find("cut.npz"), std::string::npos) << m.status().ToString();
  }
  // A flipped byte inside the (stored) v_template data fails its CRC.
  std::string bad = good;
  const size_t at = bad.find("v_template.npy") + 200;
  bad[at] = static_cast<char>(bad[at] ^ 0x55);
  testing::WriteFile(dir / "flipped.npz", bad);
  auto m = LoadSmplNpz(dir / "flipped.npz");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("CRC"), std::string::npos) << m.status().ToString();
}

TEST(NpyTest, ParsesDtypesAndShapes) {
  auto npy = [](const std::string& header, const std::string& payload) {
    std::string h = header;
    while ((10 + h.size() + 1) % 16 != 0) h += ' ';
    h += '\n';
    std::string b = std::string("\x93NUMPY\x01\x00", 8);
    b += static_cast<char>(h.size() & 0xFF);
    b += static_cast<char>(h.size() >> 8);
    return b + h + payload;
  };
  const int32_t ints[3] = {-2, 0, 7};
  auto a = ParseNpy(npy("{'descr': '<i4', 'fortran_order': False, 'shape': (3,), }",
                        std::string(reinterpret_cast<const char*>(ints), 12)),
                    "t");
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->shape, std::vector<int64_t>({3}));
  EXPECT_EQ(a->data, std::vector<double>({-2, 0, 7}));
  const uint64_t big = 4294967295u;
  auto u = ParseNpy(npy("{'descr': '<u8', 'fortran_order': False, 'shape': (1, 1), }",
                        std::string(reinterpret_cast<const char*>(&big), 8)),
                    "t");
  ASSERT_TRUE(u.ok());
  EXPECT_EQ(u->data[0], 4294967295.0);
  EXPECT_FALSE(ParseNpy("\x93NUMPY", "t").ok());
  EXPECT_FALSE(ParseNpy(npy("{'descr': '<f8', 'shape': (1,), }", std::string(8, '\0')), "t").ok());
  auto trunc = ParseNpy(
      npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }", std::string(12, '\0')),
      "x.npz key 'k'");
  ASSERT_FALSE(trunc.ok());
  EXPECT_NE(trunc.status().message().find("x.npz key 'k': truncated"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap
