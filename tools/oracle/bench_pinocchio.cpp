// Times Pinocchio's C++ algorithms the way `locoman bench dynamics` times ours (per call, the
// clock's median overhead subtracted, 64 random states cycled) and prints the same JSON report.
// Build and run with tools/oracle/bench_pinocchio.sh, which converts the URDF with Pinocchio's own
// parser in Python and hands the model over through Pinocchio's binary serialization (the pip
// wheel ships no urdfdom headers).
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/serialization.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Clock = std::chrono::steady_clock;

template <class T> inline void keep(T const& value) { asm volatile("" : : "r,m"(value) : "memory"); }

static double percentile(std::vector<double>& s, double p) {
  size_t idx = static_cast<size_t>((s.size() - 1) * p + 0.5);
  return s[idx];
}

static double overhead() {
  std::vector<double> s;
  for (int k = 0; k < 20000; ++k) {
    auto t = Clock::now();
    auto e = Clock::now();
    s.push_back(std::chrono::duration<double, std::nano>(e - t).count());
  }
  std::sort(s.begin(), s.end());
  return percentile(s, 0.5);
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s MODEL.bin [SAMPLES] [FRAME] [ROUNDS]\n", argv[0]);
    return 2;
  }
  const int samples = argc > 2 ? std::stoi(argv[2]) : 20000;
  const std::string frame_name = argc > 3 ? argv[3] : "1_FR_eef";
  const int rounds = argc > 4 ? std::max(1, std::stoi(argv[4])) : 5;
  pin::Model model;
  model.loadFromBinary(argv[1]);
  pin::Data data(model);
  const auto fid = model.existFrame(frame_name) ? model.getFrameId(frame_name) : model.nframes - 1;

  std::srand(1);
  const int n = 64;
  std::vector<Eigen::VectorXd> qs, vs, as, taus;
  for (int k = 0; k < n; ++k) {
    qs.push_back(pin::randomConfiguration(model));
    vs.push_back(Eigen::VectorXd::Random(model.nv) * 2.0);
    as.push_back(Eigen::VectorXd::Random(model.nv) * 5.0);
    taus.push_back(Eigen::VectorXd::Random(model.nv));
  }
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(model.nv);
  pin::Data::Matrix6x J = pin::Data::Matrix6x::Zero(6, model.nv);
  Eigen::VectorXd rhs(model.nv);
  const double ov = overhead();

  struct Row { std::string name; double median, p99; };
  std::vector<Row> rows;
  auto time = [&](const std::string& name, const std::function<void(int)>& f) {
    for (int k = 0; k < std::min(samples, 2000); ++k) f(k % n);
    std::vector<double> s;
    s.reserve(samples);
    for (int k = 0; k < samples; ++k) {
      auto t = Clock::now();
      f(k % n);
      auto e = Clock::now();
      s.push_back(std::max(0.0, std::chrono::duration<double, std::nano>(e - t).count() - ov));
    }
    std::sort(s.begin(), s.end());
    Row row{name, percentile(s, 0.5), percentile(s, 0.99)};
    // Keep, per algorithm, the round with the lowest median.
    for (auto& r : rows)
      if (r.name == name) {
        if (row.median < r.median) r = row;
        return;
      }
    rows.push_back(row);
  };

  for (int round = 0; round < rounds; ++round) {
  time("forward_kinematics", [&](int k) { pin::forwardKinematics(model, data, qs[k]); keep(data.oMi.back()); });
  time("forward_kinematics_acc", [&](int k) { pin::forwardKinematics(model, data, qs[k], vs[k], as[k]); keep(data.a.back()); });
  time("frame_placements", [&](int k) { pin::framesForwardKinematics(model, data, qs[k]); keep(data.oMf.back()); });
  time("frame_jacobian", [&](int k) {
    pin::computeFrameJacobian(model, data, qs[k], fid, pin::LOCAL_WORLD_ALIGNED, J);
    keep(J(0, 0));
  });
  time("jdot_qdot", [&](int k) {
    pin::forwardKinematics(model, data, qs[k], vs[k], zero);
    auto acc = pin::getFrameClassicalAcceleration(model, data, fid, pin::LOCAL_WORLD_ALIGNED);
    keep(acc);
  });
  time("crba", [&](int k) { pin::crba(model, data, qs[k]); keep(data.M(0, 0)); });
  time("rnea", [&](int k) { pin::rnea(model, data, qs[k], vs[k], as[k]); keep(data.tau[0]); });
  time("nonlinear_effects", [&](int k) { pin::nonLinearEffects(model, data, qs[k], vs[k]); keep(data.nle[0]); });
  time("gravity", [&](int k) { pin::computeGeneralizedGravity(model, data, qs[k]); keep(data.g[0]); });
  time("aba", [&](int k) { pin::aba(model, data, qs[k], vs[k], taus[k]); keep(data.ddq[0]); });
  pin::crba(model, data, qs[0]);
  data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
  time("cholesky_decompose", [&](int) { pin::cholesky::decompose(model, data); keep(data.D[0]); });
  time("cholesky_solve", [&](int k) { rhs = taus[k]; pin::cholesky::solve(model, data, rhs); keep(rhs[0]); });
  time("center_of_mass", [&](int k) { pin::centerOfMass(model, data, qs[k], false); keep(data.com[0]); });
  }

  std::printf("{\n  \"implementation\": \"pinocchio %s (C++, g++ -O3)\",\n  \"robot\": \"%s\",\n  \"nv\": %d,\n",
              PINOCCHIO_VERSION, model.name.c_str(), model.nv);
  std::printf("  \"samples\": %d,\n  \"rounds\": %d,\n  \"timer_overhead_ns\": %.1f,\n  \"results\": [\n", samples, rounds, ov);
  for (size_t i = 0; i < rows.size(); ++i)
    std::printf("    {\"name\": \"%s\", \"median_ns\": %.1f, \"p99_ns\": %.1f}%s\n", rows[i].name.c_str(), rows[i].median,
                rows[i].p99, i + 1 < rows.size() ? "," : "");
  std::printf("  ]\n}\n");
  return 0;
}
