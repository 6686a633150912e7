// The simulated cell's world model in-process: config loading, and echoes that agree with the
// hidden true geometry (TOF within the noise, amplitude following the acoustic model).
#include <gtest/gtest.h>

#include <cmath>

#include "../../support/diffraction_reference.hpp"
#include "tfcal/core/signal/tof.hpp"
#include "tfcal/sim/world.hpp"
#include "tfcal/sim/world_config.hpp"

namespace tfcal::sim {
namespace {

namespace mb = proto::modbus;

// Drives the controller through its register interface until the move is done.
bool move_to(ControllerSim& c, const core::StaubliPose& p, std::uint16_t seq) {
  std::array<std::uint16_t, mb::hr::kCount> h{};
  std::array<std::uint16_t, mb::ir::kCount> in{};
  mb::encode_pose(p, std::span<std::uint16_t, 12>(h.data() + mb::hr::kTargetPose, 12));
  h[mb::hr::kSpeedPermille] = 500;
  h[mb::hr::kWatchdogMs] = 60000;
  h[mb::hr::kCommandType] = static_cast<std::uint16_t>(mb::CommandType::move_joint);
  h[mb::hr::kCommandSeq] = seq;
  for (int i = 0; i < 100000; ++i) {
    h[mb::hr::kPcHeartbeat] = static_cast<std::uint16_t>(i);
    c.cycle(h, in, 0.004);
    if (in[mb::ir::kDoneSeq] == seq) return true;
    if (in[mb::ir::kState] == static_cast<std::uint16_t>(mb::ControllerState::error)) {
      ADD_FAILURE() << "controller error " << in[mb::ir::kErrorCode];
      return false;
    }
  }
  return false;
}

WorldConfig default_world(const char* file = "/config/simcell.toml") {
  WorldConfig w = load_world_config(std::string(TFCAL_SOURCE_DIR) + file);
  w.arm.time_scale = 0.01;
  return w;
}

double db(double x) {
  return 20 * std::log10(x);
}

// The flange pose that puts the TRUE TCP `height` above the plane z = −600 at (x, y), with the TRUE
// beam tilted by `tilt_deg` about the base x axis from straight down (tests may use the truth).
core::StaubliPose aligned(const World& w, double x, double y, double height, double tilt_deg = 0) {
  core::Transform base_T_tool = core::Transform::Identity();
  const Eigen::Vector3d beam =
      Eigen::AngleAxisd(tilt_deg * core::kDegToRad, Eigen::Vector3d::UnitX()) *
      -Eigen::Vector3d::UnitZ();
  base_T_tool.linear() = core::minimal_rotation(Eigen::Vector3d::UnitZ(), beam);
  base_T_tool.translation() = Eigen::Vector3d(x, y, -600 + height);
  return core::to_staubli(base_T_tool * w.true_flange_T_tool().inverse());
}

core::signal::TofResult measure(World& world, double gain_db, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto echoes = world.acquire_echoes(gain_db);
  const core::signal::AScan scan = render_ascan(echoes, world.config().digitizer, rng);
  core::signal::TofOptions o;
  const BeamGeometry g = world.beam_geometry();
  const double expected = 2 * g.water_path_mm / world.sound_speed_mm_per_us();
  o.gate = core::signal::Gate{expected - 1.0, expected + 1.0};
  auto r = core::signal::estimate_tof(scan, o);
  EXPECT_TRUE(r.has_value());
  return r.value_or(core::signal::TofResult{});
}

TEST(World, ShippedWorldFileLoads) {
  const WorldConfig w = load_world_config(std::string(TFCAL_SOURCE_DIR) + "/config/simcell.toml");
  EXPECT_NEAR(w.true_tool.tcp_mm.z(), 182.4, 1e-12);
  EXPECT_EQ(w.modbus.port, 5020);
  EXPECT_EQ(w.digitizer.points, 16384u);
  EXPECT_TRUE(w.pulser_table.ends_with("config/pulser_5077pr.toml")) << w.pulser_table;
  // The paper's probe: Olympus V324-SU-F5.25IN, 25 MHz, 0.25 in element, F = 5.25 in.
  ASSERT_TRUE(w.transducer.focal_length_mm);
  EXPECT_DOUBLE_EQ(*w.transducer.focal_length_mm, 133.0);
  EXPECT_DOUBLE_EQ(w.transducer.element_diameter_mm, 6.35);
  EXPECT_DOUBLE_EQ(w.digitizer_faults.spurious_echo_ratio, 0.1);
  const WorldConfig flat =
      load_world_config(std::string(TFCAL_SOURCE_DIR) + "/config/simcell-flat.toml");
  EXPECT_FALSE(flat.transducer.focal_length_mm);
  EXPECT_DOUBLE_EQ(flat.transducer.element_diameter_mm, 6.35);
  EXPECT_EQ(flat.modbus.port, w.modbus.port);
}

TEST(World, ConfigErrorsNameFileAndKey) {
  const auto err = [](const std::string& text) {
    try {
      parse_world_config(text, "w.toml");
    } catch (const WorldConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(err("[water]\ntemprature_c = 20\n"),
            "w.toml: key 'water.temprature_c': unknown key (typo?)");
  EXPECT_NE(err("[water]\ntemperature_c = 120\n").find("key 'water.temperature_c': value 120"),
            std::string::npos);
  EXPECT_NE(err("[tool]\naxis = [0, 0]\n").find("key 'tool.axis': expected an array of 3"),
            std::string::npos);
  EXPECT_NE(err("[tool]\naxis = [0, 0, 0]\n").find("the axis is zero"), std::string::npos);
  EXPECT_NE(err("seed = \"x\"\n").find("key 'seed': expected an integer"), std::string::npos);
  EXPECT_NE(err("[faults.robot]\nrefuse_moves = [0]\n").find("positive integers"),
            std::string::npos);
  EXPECT_NE(err("[water\n").find("w.toml:1: TOML syntax"), std::string::npos);
  EXPECT_NE(err("[transducer]\nfocal_length_mm = 1\n").find("key 'transducer.focal_length_mm'"),
            std::string::npos);
  EXPECT_EQ(parse_world_config("[faults.digitizer]\nspurious_echo_ratio = 0.3\n", "w.toml")
                .digitizer_faults.spurious_echo_ratio,
            0.3);
}

TEST(World, EchoTofMatchesTheHiddenGeometry) {
  World world(default_world());
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 10, 50, 0.05), 1));
  const BeamGeometry g = world.beam_geometry();
  ASSERT_TRUE(g.hits_plane);
  EXPECT_NEAR(g.water_path_mm, 50, 2.0);  // the arm's D–H errors move it by tenths of a mm
  EXPECT_GT(g.board_coverage, 0.999);
  const auto r = measure(world, 20, 11);
  ASSERT_TRUE(r.echo);
  // The envelope arrives at 2Δl/c plus the diffraction delay (checked against independent
  // references in tests/unit/sim/test_transducer_field.cpp; ≈ 1.5 ns at 50 mm for this probe).
  // The model fit's TOF sits a few ns from the rendered pulse's envelope peak (docs/tof.md).
  const double expected = 2 * g.water_path_mm / world.sound_speed_mm_per_us() +
                          world.field().tof_shift_us(g.water_path_mm);
  EXPECT_NEAR(r.tof_us, expected, 0.010) << "SNR " << r.snr_db;
  EXPECT_GT(r.snr_db, 30);
  // The reported pose is not where the arm is: the calibration must live with that.
  const double err = (world.controller().reported_flange().translation() -
                      world.controller().true_flange().translation())
                         .norm();
  EXPECT_GT(err, 0.02);
}

TEST(World, FocusedProbeAmplitudeFollowsThePublishedFieldFigures) {
  // The paper's probe (F = 133 mm) through the whole chain: world → A-scan → TOF estimator's
  // envelope amplitude. Expected values are the published angular-spectrum figures (issue 8,
  // its reference notes §1.4), not the model's.
  WorldConfig cfg = default_world();
  cfg.digitizer.points = 32768;  // 328 µs: the focus (2·133/c = 179 µs) in the record
  // The published figures are diffraction alone: switch off the renderer's water f² loss (tested on
  // its own in test_signal_echo.cpp) so that the path-to-path ratio compares like with like.
  cfg.digitizer.pulse.water_attenuation_db_per_cm_mhz2 = 0;
  World world(cfg);
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 50), 1));
  const double a0 = measure(world, 10, 1).envelope_peak_v;
  // Short of the focus the lobe is flat-topped: +0.7 dB at 0.5°, −1.9 dB at 1° (±1 dB).
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 50, 0.5), 2));
  EXPECT_NEAR(db(measure(world, 10, 2).envelope_peak_v / a0), 0.7, 1.0)
      << "tilt " << world.beam_geometry().tilt_deg;
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 50, 1.0), 3));
  EXPECT_NEAR(db(measure(world, 10, 3).envelope_peak_v / a0), -1.9, 1.0);
  // "The echo amplitude peaks near the focus, and is about 11 dB lower at 50 mm" (±1.5 dB).
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 133), 4));
  const double af = measure(world, 10, 4).envelope_peak_v;
  EXPECT_NEAR(db(af / a0), 11.0, 1.5);
  // At the focus the lobe is peaked: −2.5 dB at 0.5°, −12.9 dB at 1°.
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 133, 0.5), 5));
  EXPECT_NEAR(db(measure(world, 10, 5).envelope_peak_v / af), -2.5, 1.0);
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 133, 1.0), 6));
  EXPECT_NEAR(db(measure(world, 10, 6).envelope_peak_v / af), -12.9, 1.0);
}

TEST(World, BoardEdgeHalvesTheEchoAndBeyondItThereIsNone) {
  // A straight edge through the beam axis keeps half of the axisymmetric mirror integral (−6 dB)
  // whatever the field; the arm's D–H errors put the axis a few tenths of a mm off the edge.
  World world(default_world());
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 50), 1));
  const double a0 = measure(world, 20, 1).envelope_peak_v;
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 950, 0, 50), 2));
  const BeamGeometry ge = world.beam_geometry();
  const double s = 150 - (ge.incidence_point_mm.x() - 800);  // axis to the edge, > 0 on the board
  ASSERT_LT(std::abs(s), 0.6);
  EXPECT_NEAR(measure(world, 20, 2).envelope_peak_v / a0, 0.5, 0.1 + 0.3 * std::abs(s)) << s;
  // 40 mm past the edge: nothing comes back.
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 990, 0, 50), 3));
  EXPECT_FALSE(measure(world, 20, 3).echo);
}

TEST(World, FlatProbeEchoIsTheDiffractionLossTimesTheGain) {
  // The flat piston at normal incidence: the echo is amplitude_v × gain × the broadband
  // Rogers–Van Buren diffraction loss (an independent closed form, tests/support); the renderer's
  // water loss over water_path_mm is switched off here.
  WorldConfig cfg = default_world("/config/simcell-flat.toml");
  cfg.digitizer.pulse.water_attenuation_db_per_cm_mhz2 = 0;  // diffraction alone (see above)
  cfg.echo.amplitude_jitter = 0;  // the shot-to-shot fluctuation has its own test
  World world(cfg);
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 60), 1));
  const BeamGeometry g = world.beam_geometry();
  ASSERT_LT(g.tilt_deg, 0.05);
  const auto& t = world.config().transducer;
  const double diffraction =
      testref::flat_piston_echo(t.frequency_mhz, t.fractional_bandwidth, g.water_path_mm,
                                t.element_diameter_mm / 2, world.sound_speed_mm_per_us())
          .amplitude;
  // A residual tilt θ costs ≈ 1.3 dB·(θ/0.1°)² (§1.4's −1.3 dB at 0.1°).
  const double tilt_db = 1.3 * std::pow(g.tilt_deg / 0.1, 2);
  for (const double gain_db : {20.0, 26.0}) {
    const double expected =
        world.config().echo.amplitude_v * std::pow(10.0, gain_db / 20) * diffraction;
    const double got = measure(world, gain_db, 5).envelope_peak_v;
    EXPECT_NEAR(db(got / expected), -tilt_db, 0.25) << gain_db << " dB, tilt " << g.tilt_deg;
  }
  const auto echoes = world.acquire_echoes(20);
  ASSERT_EQ(echoes.size(), 2u);
  EXPECT_DOUBLE_EQ(echoes[0].water_path_mm, g.water_path_mm);
  EXPECT_DOUBLE_EQ(echoes[1].water_path_mm, 2 * g.water_path_mm);  // the second bounce
  EXPECT_NEAR(echoes[1].delay_us, 2 * echoes[0].delay_us, 0.01);
}

TEST(World, InjectedEchoFaults) {
  WorldConfig w = default_world();
  w.digitizer_faults.drop_echo_at = {1};
  w.digitizer_faults.spurious_echo_at = {2};
  World world(w);
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 50), 1));
  EXPECT_TRUE(world.acquire_echoes(20).empty());  // acquisition 1: dropped
  const auto e2 = world.acquire_echoes(20);       // acquisition 2: an extra early echo
  ASSERT_EQ(e2.size(), 3u);
  EXPECT_LT(e2[2].delay_us, 0.7 * e2[0].delay_us);
  // Its size is the world file's ratio (default −20 dB) of the echo at normal incidence.
  EXPECT_NEAR(e2[2].amplitude_v / e2[0].amplitude_v, 0.1, 0.01);
  EXPECT_EQ(world.acquire_echoes(20).size(), 2u);  // main + second bounce
  EXPECT_EQ(world.acquisitions(), 3);
}

// An arm whose true pose is deterministic FK of its joints (no repeatability draw, no encoder
// noise) and echoes with no shot-to-shot fluctuation: the geometry tests below score against FK.
WorldConfig geometry_world(bool arm_errors) {
  WorldConfig w = default_world();
  w.arm.repeatability_mm = 0;
  w.arm.repeatability_rad = 0;
  w.arm.encoder_noise_deg = 0;
  w.echo.amplitude_jitter = 0;
  if (!arm_errors) {
    w.arm.dh_length_sigma_mm = 0;
    w.arm.dh_angle_sigma_deg = 0;
  }
  return w;
}

// The TRUE beam for the controller's current joints, from the accessor's FK and the true tool
// (an independent path from World::beam_geometry): origin and unit direction in the base frame.
std::pair<Eigen::Vector3d, Eigen::Vector3d> true_beam(const World& w) {
  const core::Transform f = w.flange_for_joints(w.controller().joints()).true_base_T_flange;
  const auto& tool = w.config().true_tool;
  return {f * tool.tcp_mm, (f.linear() * tool.axis).normalized()};
}

double main_echo_v(World& w) {
  const auto e = w.acquire_echoes(0);
  return e.empty() ? 0.0 : e[0].amplitude_v;
}

// The flange pose that turns the true tool's frame of `base` by `angle_deg` about the base-frame
// `axis` through the true TCP (a peak-up move about the TCP).
core::StaubliPose turned_about_tcp(const World& w, const core::StaubliPose& base,
                                   const Eigen::Vector3d& axis, double angle_deg) {
  core::Transform base_T_tool = core::to_transform(base) * w.true_flange_T_tool();
  base_T_tool.linear() =
      Eigen::AngleAxisd(angle_deg * core::kDegToRad, axis) * base_T_tool.linear();
  return core::to_staubli(base_T_tool * w.true_flange_T_tool().inverse());
}

TEST(World, AmplitudeJitterIsOneGaussianFactorPerAcquisition) {
  WorldConfig cfg = default_world();
  cfg.echo.amplitude_jitter = 0.02;
  World world(cfg);
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 800, 0, 80), 1));
  WorldConfig quiet = cfg;
  quiet.echo.amplitude_jitter = 0;
  World still(quiet);  // same seed: the same arm, so the same pose and the same factors
  ASSERT_TRUE(move_to(still.controller(), aligned(still, 800, 0, 80), 1));
  const auto ref = still.acquire_echoes(20);
  ASSERT_EQ(ref.size(), 2u);
  EXPECT_EQ(still.acquire_echoes(20)[0].amplitude_v, ref[0].amplitude_v);  // 0: off
  const int n = 20000;
  double sum = 0, sum2 = 0, sum3 = 0;
  for (int i = 0; i < n; ++i) {
    const auto e = world.acquire_echoes(20);
    ASSERT_EQ(e.size(), 2u);
    const double r = e[0].amplitude_v / ref[0].amplitude_v - 1;
    // The second bounce carries the same factor (one draw per acquisition).
    EXPECT_NEAR(e[1].amplitude_v / ref[1].amplitude_v - 1, r, 1e-12);
    EXPECT_EQ(e[0].delay_us, ref[0].delay_us);  // the TOF is untouched
    sum += r;
    sum2 += r * r;
    sum3 += r * r * r;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  // Sampling errors of a Gaussian: σ/√n on the mean, σ/√(2n) on σ; the skewness ≈ 0 (±√(6/n)).
  EXPECT_LT(std::abs(mean), 4 * 0.02 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(var), 0.02, 4 * 0.02 / std::sqrt(2.0 * n));
  const double skew = (sum3 / n - 3 * mean * var - mean * mean * mean) / std::pow(var, 1.5);
  EXPECT_LT(std::abs(skew), 4 * std::sqrt(6.0 / n));
  // Reproducible for the seed; the world file's key.
  World again(cfg);
  ASSERT_TRUE(move_to(again.controller(), aligned(again, 800, 0, 80), 1));
  World again2(cfg);
  ASSERT_TRUE(move_to(again2.controller(), aligned(again2, 800, 0, 80), 1));
  EXPECT_EQ(again.acquire_echoes(20)[0].amplitude_v, again2.acquire_echoes(20)[0].amplitude_v);
  EXPECT_DOUBLE_EQ(
      parse_world_config("[echo]\namplitude_jitter = 0.015\n", "w.toml").echo.amplitude_jitter,
      0.015);
  EXPECT_DOUBLE_EQ(parse_world_config("", "w.toml").echo.amplitude_jitter, 0.01);
}

TEST(World, FlangeForJointsIsWhereTheWorldRendersTheBeam) {
  WorldConfig cfg = geometry_world(true);
  World world(cfg);
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 820, 30, 133, 0.3), 1));
  const core::Joints q = world.controller().joints();
  const FlangeTruth t = world.flange_for_joints(q);
  // True: where the arm is (no repeatability draw here); reported: what the controller publishes.
  EXPECT_TRUE(t.true_base_T_flange.isApprox(world.controller().true_flange(), 1e-12));
  EXPECT_TRUE(t.reported_base_T_flange.isApprox(world.controller().reported_flange(), 1e-12));
  EXPECT_TRUE(
      t.reported_base_T_flange.isApprox(core::forward_kinematics(cfg.arm.nominal, q), 1e-12));
  // The arm's absolute-accuracy error: tenths of a mm between the two.
  const double err =
      (t.true_base_T_flange.translation() - t.reported_base_T_flange.translation()).norm();
  EXPECT_GT(err, 0.02);
  EXPECT_LT(err, 3.0);
  // The beam the world renders starts where FK_true × the true tool says.
  const auto [o, d] = true_beam(world);
  const BeamGeometry g = world.beam_geometry();
  const double path = (o.z() + 600) / -d.z();
  EXPECT_NEAR(g.water_path_mm, path, 1e-9);
  EXPECT_LT((g.incidence_point_mm - (o + path * d)).norm(), 1e-9);
  // Without D–H errors the two coincide.
  World exact(geometry_world(false));
  const FlangeTruth e = exact.flange_for_joints(q);
  EXPECT_TRUE(e.true_base_T_flange.isApprox(e.reported_base_T_flange, 1e-12));
}

TEST(World, TiltAboutTheTcpAtTheFocusPeaksAtNormalIncidence) {
  // The peak-up observable with the arm's D–H errors on: amplitude vs flange tilt about the TCP at
  // the focus (133 mm). The peak sits where the TRUE beam (FK_true × true tool, computed here) is
  // normal to the board, whatever the reported pose says; off the peak the loss follows the
  // published angular-spectrum figures at the focus (issue 8's reference: −0.5/−2.5/−6.8/−12.9 dB
  // at 0.25/0.5/0.75/1°), for either sign and about either tilt axis.
  World world(geometry_world(true));
  const core::StaubliPose centre = aligned(world, 800, 0, 133);
  std::uint16_t seq = 1;
  const double ref_db[] = {-0.5, -2.5, -6.8, -12.9};
  const double ref_deg[] = {0.25, 0.5, 0.75, 1.0};
  for (const Eigen::Vector3d axis : {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()}) {
    const Eigen::Vector3d across = Eigen::Vector3d::UnitZ().cross(axis);  // tilt direction of −z
    // Vertex of a parabola through log-amplitude at −0.2, 0, +0.2°, and the signed true tilt.
    std::vector<double> la, phi;
    for (const double a : {-0.2, 0.0, 0.2}) {
      ASSERT_TRUE(move_to(world.controller(), turned_about_tcp(world, centre, axis, a), seq++));
      la.push_back(std::log(main_echo_v(world)));
      phi.push_back(std::asin(true_beam(world).second.dot(across)) * core::kRadToDeg);
    }
    const double vertex = 0.2 * (la[0] - la[2]) / (2 * (la[0] - 2 * la[1] + la[2]));
    // Where the true beam's tilt component along `across` is zero (linear in the angle here).
    const double zero = -phi[1] / ((phi[2] - phi[0]) / 0.4);
    EXPECT_NEAR(vertex, zero, 0.003) << "axis " << axis.transpose();
    EXPECT_GT(std::abs(zero), 1e-4);  // the arm's errors do move the peak off the nominal pose
    ASSERT_TRUE(move_to(world.controller(), turned_about_tcp(world, centre, axis, zero), seq++));
    const double peak = main_echo_v(world);
    for (int i = 0; i < 4; ++i)
      for (const double sign : {-1.0, 1.0}) {
        ASSERT_TRUE(move_to(world.controller(),
                            turned_about_tcp(world, centre, axis, zero + sign * ref_deg[i]),
                            seq++));
        EXPECT_NEAR(db(main_echo_v(world) / peak), ref_db[i], 0.5)
            << "axis " << axis.transpose() << " tilt " << sign * ref_deg[i];
      }
  }
}

TEST(World, BoardEdgeHalfAmplitudeIsWhereTheTrueAxisCrossesIt) {
  // The edge observable with the arm's D–H errors on, at the focus: translating the beam across
  // the board's +x edge (x = 950), the amplitude falls to half (−6 dB, exact by symmetry of the
  // mirror integral) where the TRUE beam axis meets the edge line, computed here from FK_true and
  // the true tool. The 10–90 % width is that of the pulse-echo focal spot: for a bell-shaped
  // spot of −6 dB width w the edge rises over ≈ 0.95–1.1 w (a Gaussian gives 1.09 w), and w =
  // 1.02·F·c/(f·D) = 1.267 mm (Olympus' transducer notes): checked within ±20 %.
  World world(geometry_world(true));
  std::uint16_t seq = 1;
  ASSERT_TRUE(move_to(world.controller(), aligned(world, 900, 0, 133), seq++));
  const double inside = main_echo_v(world);
  std::vector<double> s, ratio;  // true axis-to-edge distance (> 0 on the board), amplitude ratio
  for (double x = 947.5; x <= 952.5 + 1e-9; x += 0.1) {
    ASSERT_TRUE(move_to(world.controller(), aligned(world, x, 0, 133), seq++));
    const auto [o, d] = true_beam(world);
    const Eigen::Vector3d hit = o + (o.z() + 600) / -d.z() * d;
    s.push_back(950 - hit.x());
    ratio.push_back(main_echo_v(world) / inside);
  }
  // s falls as x rises: find the crossings of 0.5, 0.1 and 0.9 by linear interpolation.
  const auto crossing = [&](double level) {
    for (std::size_t k = 1; k < s.size(); ++k)
      if ((ratio[k - 1] - level) * (ratio[k] - level) <= 0)
        return s[k - 1] + (level - ratio[k - 1]) / (ratio[k] - ratio[k - 1]) * (s[k] - s[k - 1]);
    ADD_FAILURE() << "no crossing of " << level;
    return 0.0;
  };
  EXPECT_NEAR(crossing(0.5), 0.0, 0.005);  // 5 µm: the 0.1 mm sampling's interpolation error
  const double w = 1.02 * 133 * world.sound_speed_mm_per_us() / (25 * 6.35);
  EXPECT_NEAR(crossing(0.9) - crossing(0.1), w, 0.2 * w);
  // The arm's errors put the true crossing off the commanded one by tenths of a mm.
  EXPECT_GT(std::abs(s[25] - 0.0), 0.01);
}

}  // namespace
}  // namespace tfcal::sim
