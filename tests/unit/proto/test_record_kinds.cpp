// Record kinds (tof, peakup, edge) in the records CSV and the problem file's version-2 keys.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tfcal/proto/problem.hpp"
#include "tfcal/proto/record.hpp"

namespace tfcal::proto {
namespace {

constexpr const char* kPose = "1,2,3,4,5,6,67.5,0.8";

TEST(RecordKinds, NamesRoundTrip) {
  EXPECT_EQ(to_string(RecordKind::tof), "tof");
  EXPECT_EQ(to_string(RecordKind::peakup), "peakup");
  EXPECT_EQ(to_string(RecordKind::edge), "edge");
  for (RecordKind k : {RecordKind::tof, RecordKind::peakup, RecordKind::edge})
    EXPECT_EQ(parse_record_kind(to_string(k)), k);
  EXPECT_FALSE(parse_record_kind("Edge"));
  EXPECT_FALSE(parse_record_kind(""));
}

TEST(RecordKinds, ParsesKindGroupEdgeAndEmptyFields) {
  const std::string text = std::string("x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude,") +
                           "kind,group,edge\n" + kPose + ",,,\n" + kPose + ",tof,,\n" + kPose +
                           ",peakup,3,\n" + kPose + ",edge,+7,2\n";
  auto r = parse_records_csv(text);
  ASSERT_TRUE(r) << r.error().to_string();
  ASSERT_EQ(r->size(), 4u);
  EXPECT_EQ((*r)[0].kind, RecordKind::tof);
  EXPECT_FALSE((*r)[0].group);
  EXPECT_FALSE((*r)[0].edge);
  EXPECT_EQ((*r)[1].kind, RecordKind::tof);
  EXPECT_EQ((*r)[2].kind, RecordKind::peakup);
  EXPECT_EQ((*r)[2].group, 3);
  EXPECT_FALSE((*r)[2].edge);
  EXPECT_EQ((*r)[3].kind, RecordKind::edge);
  EXPECT_EQ((*r)[3].group, 7);
  EXPECT_EQ((*r)[3].edge, 2);
}

TEST(RecordKinds, AbsentColumnsMeanTof) {
  auto r = parse_records_csv(std::string("x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude\n") +
                             kPose + "\n");
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)[0].kind, RecordKind::tof);
  EXPECT_FALSE((*r)[0].group);
  EXPECT_FALSE((*r)[0].edge);
}

struct Bad {
  const char* rows;  // kind,group,edge fields of the 2nd data row
  const char* column;
};

TEST(RecordKinds, ValidationNamesLineAndColumn) {
  const Bad cases[] = {
      {"peakup,,", "group"},  {"edge,,1", "group"},  {"edge,4,", "edge"},
      {"peakup,4,1", "edge"}, {"tof,,0", "edge"},    {"bogus,1,", "kind"},
      {"peakup,x,", "group"}, {"edge,1,-1", "edge"}, {"edge,1,2.5", "edge"},
  };
  for (const Bad& c : cases) {
    // Line 1 comment, 2 header, 3 a good row, 4 the bad row.
    const std::string text =
        std::string("# c\nx_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude,kind,group,edge\n") +
        kPose + ",peakup,1,\n" + kPose + "," + c.rows + "\n";
    auto r = parse_records_csv(text);
    ASSERT_FALSE(r) << c.rows;
    EXPECT_EQ(r.error().line, 4u) << c.rows;
    EXPECT_EQ(r.error().column, c.column) << c.rows << ": " << r.error().to_string();
  }
  // A group column without a kind column: every row is tof; a tof row may carry a group.
  auto r = parse_records_csv(
      std::string("x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude,group\n") + kPose + ",5\n");
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)[0].group, 5);
  // An edge column alone: every row is tof, so a non-empty edge is an error.
  r = parse_records_csv(std::string("x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude,edge\n") +
                        kPose + ",0\n");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().column, "edge");
}

TEST(RecordKinds, FormatWritesTheColumnsOnlyWhenNeeded) {
  Record t;
  t.tof_us = 1.5;
  // TOF-only: exactly the old header.
  EXPECT_EQ(format_records_csv({t}),
            "x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude\n0,0,0,0,0,0,1.5,0\n");
  Record p = t, e = t;
  p.kind = RecordKind::peakup;
  p.group = 0;
  e.kind = RecordKind::edge;
  e.group = 12;
  e.edge = 3;
  const std::string text = format_records_csv({t, p, e});
  EXPECT_EQ(text,
            "x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude,kind,group,edge\n"
            "0,0,0,0,0,0,1.5,0,tof,,\n"
            "0,0,0,0,0,0,1.5,0,peakup,0,\n"
            "0,0,0,0,0,0,1.5,0,edge,12,3\n");
  auto back = parse_records_csv(text);
  ASSERT_TRUE(back) << back.error().to_string();
  ASSERT_EQ(back->size(), 3u);
  EXPECT_EQ((*back)[1].kind, RecordKind::peakup);
  EXPECT_EQ((*back)[1].group, 0);
  EXPECT_EQ((*back)[2].edge, 3);
}

constexpr const char* kKeys =
    "plane = 0,0,1,600\nsound_speed_mm_per_us = 1.48\nnominal_tcp_mm = 0,0,180\n"
    "nominal_axis = 0,0,1\n";

TEST(ProblemFileV2, ReadsVersionOneAndTwo) {
  const std::string recs = "[records]\nx_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude\n";
  for (const char* v : {"1", "2"}) {
    auto p = parse_problem(std::string("format = tfcal-problem ") + v + "\n" + kKeys + recs);
    ASSERT_TRUE(p) << v << ": " << p.error().to_string();
    EXPECT_FALSE(p->robot_position_sigma_mm);
    EXPECT_FALSE(p->robot_orientation_sigma_urad);
    EXPECT_FALSE(p->tof_sigma_us);
    EXPECT_FALSE(p->estimator);
  }
  auto p = parse_problem(std::string("format = tfcal-problem 0\n") + kKeys + recs);
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().column, "format");
}

TEST(ProblemFileV2, NoiseKeysAndEstimatorRoundTrip) {
  ProblemFile f;
  f.sound_speed_mm_per_us = 1.48;
  f.robot_position_sigma_mm = 0.011;
  f.robot_orientation_sigma_urad = 25;
  f.tof_sigma_us = 0.1 + 0.2;
  f.estimator = Estimator::tof_only;
  Record e;
  e.kind = RecordKind::edge;
  e.group = 1;
  e.edge = 0;
  f.records = {e};
  const std::string text = format_problem(f);
  EXPECT_NE(text.find("format = tfcal-problem 2\n"), std::string::npos);
  EXPECT_NE(text.find("robot_orientation_sigma_urad = 25\n"), std::string::npos);
  EXPECT_NE(text.find("estimator = tof_only\n"), std::string::npos);
  auto q = parse_problem(text);
  ASSERT_TRUE(q) << q.error().to_string();
  EXPECT_EQ(q->robot_position_sigma_mm, 0.011);
  EXPECT_EQ(q->robot_orientation_sigma_urad, 25);
  EXPECT_EQ(q->tof_sigma_us, 0.1 + 0.2);
  EXPECT_EQ(q->estimator, Estimator::tof_only);
  ASSERT_EQ(q->records.size(), 1u);
  EXPECT_EQ(q->records[0].kind, RecordKind::edge);
  // Absent keys are not written.
  const std::string plain = format_problem(ProblemFile{});
  EXPECT_EQ(plain.find("sigma"), std::string::npos);
  EXPECT_EQ(plain.find("estimator"), std::string::npos);
}

TEST(ProblemFileV2, BadValuesNameLineAndKey) {
  const std::string head = "format = tfcal-problem 2\n";
  for (const char* line :
       {"estimator = best", "tof_sigma_us = -1", "robot_position_sigma_mm = x"}) {
    auto p = parse_problem(head + kKeys + line + "\n[records]\nx_mm\n");
    ASSERT_FALSE(p) << line;
    EXPECT_EQ(p.error().line, 6u) << line;
    const std::string l(line);
    EXPECT_EQ(p.error().column, l.substr(0, l.find(' '))) << line;
  }
}

}  // namespace
}  // namespace tfcal::proto
