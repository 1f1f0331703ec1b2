#include "geometry/camera_tensors.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace mvpose::geometry {
namespace {

TEST(CameraTensors, ProjectionTensorStacksKRt) {
  std::vector<Camera> cameras(2);
  cameras[1].K << 800.0, 0.0, 320.0, 0.0, 810.0, 240.0, 0.0, 0.0, 1.0;
  cameras[1].t = Eigen::Vector3d(1.0, -2.0, 3.0);
  const auto p = projection_tensor(cameras);
  ASSERT_EQ(p.sizes(), (std::vector<int64_t>{2, 3, 4}));
  EXPECT_EQ(p.scalar_type(), torch::kFloat64);
  EXPECT_TRUE(torch::equal(p[0], torch::eye(3, 4, torch::kFloat64)));
  // K [I | t] by hand: the last column is K t.
  const auto expected = torch::tensor({{800.0, 0.0, 320.0, 800.0 + 960.0},
                                       {0.0, 810.0, 240.0, -1620.0 + 720.0},
                                       {0.0, 0.0, 1.0, 3.0}},
                                      torch::kFloat64);
  EXPECT_TRUE(torch::allclose(p[1], expected, 0.0, 1e-12));
}

TEST(CameraTensors, EigenAndTensorRoundTripKeepsLayout) {
  Eigen::MatrixXd m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  const auto t = to_tensor(m);
  ASSERT_EQ(t.sizes(), (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(t[0][2].item<double>(), 3.0);
  EXPECT_EQ(t[1][0].item<double>(), 4.0);
  EXPECT_EQ(to_eigen(t.to(torch::kFloat32)), m);
  EXPECT_EQ(to_eigen(t.t()), m.transpose());
}

}  // namespace
}  // namespace mvpose::geometry
