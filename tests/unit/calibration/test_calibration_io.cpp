// The calibration boundary: request parsing, the CSV importer's errors (row and column named),
// unit conversion, report -> material and predict.
#include <gtest/gtest.h>

#include "colonsim/jobs/calibration_io.hpp"

namespace cal = colonsim::calibration;
using colonsim::jobs::FieldError;
using nlohmann::json;

namespace {

json test_body(const std::string& csv, json columns, json units, json extra = json::object()) {
  json t = {
      {"name", "t1"}, {"mode", "uniaxial"}, {"csv", csv}, {"columns", columns}, {"units", units}};
  for (auto it = extra.begin(); it != extra.end(); ++it) t[it.key()] = it.value();
  return {{"tests", json::array({t})}, {"effects", "auto"}};
}

const std::string kGood =
    "Time,Stretch,Stress\n0,1.0,0\n1,1.1,10\n2,1.2,22\n3,1.3,35\n4,1.4,50\n5,1.5,70\n";

/// A time / displacement / force test named as a German testing machine exports it, on a
/// 30 mm × 10 mm × 2 mm specimen.
json zeit_weg_kraft_body(const std::string& csv) {
  return test_body(
      csv, {{"time", "Zeit"}, {"displacement", "Weg"}, {"force", "Kraft"}}, json::object(),
      {{"specimen", {{"gauge_length_mm", 30}, {"width_mm", 10}, {"thickness_mm", 2}}}});
}

bool has_error(const std::vector<FieldError>& e, const std::string& pointer,
               const std::string& text) {
  for (const auto& x : e) {
    if (x.pointer == pointer && x.message.find(text) != std::string::npos) return true;
  }
  return false;
}

std::string dump(const std::vector<FieldError>& e) {
  std::string s;
  for (const auto& x : e) s += x.pointer + ": " + x.message + "\n";
  return s;
}

}  // namespace

TEST(CalibrationImport, SemicolonDecimalCommaHeaderAndCommentLines) {
  const std::string csv =
      "# exported by a testing machine\nSpecimen;A7\n"
      "Zeit [s];Weg [mm];Kraft [N]\n"
      "0,0;0,0;0,00\n0,5;1,5;0,25\n1,0;3,0;0,55\n1,5;4,5;0,90\n2,0;6,0;1,30\n2,5;7,5;1,80\n";
  auto p = colonsim::jobs::parse_calibration_request(zeit_weg_kraft_body(csv));
  ASSERT_TRUE(p.ok()) << dump(p.errors);
  const auto& t = p.request.tests[0];
  ASSERT_EQ(t.stretch.size(), 6u);
  EXPECT_TRUE(t.has_time);
  EXPECT_DOUBLE_EQ(t.t_s[3], 1.5);
  EXPECT_NEAR(t.stretch[2], 1.0 + 3.0 / 30.0, 1e-12);        // 1 + u/L0
  EXPECT_NEAR(t.stress_pa[5], 1.80 / (10e-3 * 2e-3), 1e-6);  // F / (w t), Pa
}

TEST(CalibrationImport, AUnitsRowUnderTheNamesGivesEachColumnItsUnit) {
  // "Zeit,Weg,Kraft" then "s,mm,N": the second row is the units, not the header (read as the
  // header, the request's column names would be "not in the header ('s', 'mm', 'N')").
  const std::string csv =
      "Zeit,Weg,Kraft\ns,mm,N\n0,0,0\n0.5,1.5,0.25\n1,3,0.55\n1.5,4.5,0.9\n2,6,1.3\n"
      "2.5,7.5,1.8\n";
  auto p = colonsim::jobs::parse_calibration_request(zeit_weg_kraft_body(csv));
  ASSERT_TRUE(p.ok()) << dump(p.errors);
  const auto& t = p.request.tests[0];
  EXPECT_NEAR(t.stretch[2], 1.0 + 3.0 / 30.0, 1e-12);        // mm from the units row
  EXPECT_NEAR(t.stress_pa[5], 1.80 / (10e-3 * 2e-3), 1e-6);  // N from the units row
  // Bracketed units merge the same way; a row of names under names is left alone.
  auto tab = colonsim::jobs::read_csv("t,u,F\n[s],[mm],[kN]\n0,0,0\n1,1,1\n");
  ASSERT_TRUE(tab);
  EXPECT_EQ(tab.value().header, (std::vector<std::string>{"t [s]", "u [mm]", "F [kN]"}));
  auto names = colonsim::jobs::read_csv("a,b\nt,u\n0,0\n1,1\n");
  ASSERT_TRUE(names);
  EXPECT_EQ(names.value().header, (std::vector<std::string>{"t", "u"}));
}

TEST(CalibrationImport, UnitsFromRequestAndHeaderSuffix) {
  const std::string csv = "time_s,strain,stress_kPa\n0,0,0\n1,5,1\n2,10,2.2\n3,15,3.6\n4,20,5.1\n";
  auto p = colonsim::jobs::parse_calibration_request(
      test_body(csv, {{"time", "time_s"}, {"strain", "strain"}, {"stress", "stress_kPa"}},
                {{"strain", "%"}}));
  ASSERT_TRUE(p.ok()) << dump(p.errors);
  EXPECT_NEAR(p.request.tests[0].stretch[2], 1.10, 1e-12);
  EXPECT_NEAR(p.request.tests[0].stress_pa[4], 5100.0, 1e-9);
}

TEST(CalibrationImport, MissingColumnNamesTheColumnAndTheHeader) {
  auto p = colonsim::jobs::parse_calibration_request(test_body(
      kGood, {{"time", "Time"}, {"stretch", "Stretch"}, {"stress", "Kraft"}}, {{"stress", "kPa"}}));
  ASSERT_FALSE(p.ok());
  EXPECT_TRUE(has_error(p.errors, "/tests/0/columns/stress", "'Kraft' is not in the header"))
      << dump(p.errors);
}

TEST(CalibrationImport, NanCellNamesRowAndColumn) {
  const std::string csv = "Time,Stretch,Stress\n0,1.0,0\n1,1.1,10\n2,1.2,nan\n3,1.3,35\n4,1.4,50\n";
  auto p = colonsim::jobs::parse_calibration_request(test_body(
      csv, {{"time", "Time"}, {"stretch", "Stretch"}, {"stress", "Stress"}}, {{"stress", "kPa"}}));
  ASSERT_FALSE(p.ok());
  EXPECT_TRUE(has_error(p.errors, "/tests/0/csv", "row 3 (line 4), column 'Stress'"))
      << dump(p.errors);
}

TEST(CalibrationImport, TooFewPoints) {
  const std::string csv = "Stretch,Stress\n1.0,0\n1.1,10\n1.2,20\n";
  auto p = colonsim::jobs::parse_calibration_request(
      test_body(csv, {{"stretch", "Stretch"}, {"stress", "Stress"}}, {{"stress", "Pa"}}));
  ASSERT_FALSE(p.ok());
  EXPECT_TRUE(has_error(p.errors, "/tests/0/csv", "3 data rows; at least 5")) << dump(p.errors);
}

TEST(CalibrationImport, NonMonotonicStretchWithoutTime) {
  const std::string csv = "Stretch,Stress\n1.0,0\n1.1,10\n1.2,20\n1.15,18\n1.3,30\n1.4,40\n";
  auto p = colonsim::jobs::parse_calibration_request(
      test_body(csv, {{"stretch", "Stretch"}, {"stress", "Stress"}}, {{"stress", "Pa"}}));
  ASSERT_FALSE(p.ok());
  EXPECT_TRUE(
      has_error(p.errors, "/tests/0/csv", "row 4 (line 5), column 'Stretch': stretch decreases"))
      << dump(p.errors);
}

TEST(CalibrationImport, TimeMustIncrease) {
  const std::string csv = "Time,Stretch,Stress\n0,1.0,0\n1,1.1,10\n1,1.2,20\n3,1.3,30\n4,1.4,40\n";
  auto p = colonsim::jobs::parse_calibration_request(test_body(
      csv, {{"time", "Time"}, {"stretch", "Stretch"}, {"stress", "Stress"}}, {{"stress", "Pa"}}));
  ASSERT_FALSE(p.ok());
  EXPECT_TRUE(has_error(p.errors, "/tests/0/csv", "row 3 (line 4), column 'Time'"))
      << dump(p.errors);
}

TEST(CalibrationImport, ImpossibleAndMissingUnits) {
  auto p = colonsim::jobs::parse_calibration_request(
      test_body(kGood, {{"time", "Time"}, {"stretch", "Stretch"}, {"stress", "Stress"}},
                {{"stress", "mm"}, {"time", "parsec"}}));
  ASSERT_FALSE(p.ok());
  EXPECT_TRUE(has_error(p.errors, "/tests/0/units/stress", "'mm' is not a stress unit"))
      << dump(p.errors);
  EXPECT_TRUE(has_error(p.errors, "/tests/0/units/time", "not a time unit")) << dump(p.errors);
  auto q = colonsim::jobs::parse_calibration_request(test_body(
      kGood, {{"time", "Time"}, {"stretch", "Stretch"}, {"stress", "Stress"}}, json::object()));
  EXPECT_TRUE(has_error(q.errors, "/tests/0/units/stress", "is required")) << dump(q.errors);
}

TEST(CalibrationImport, SpecimenRequiredForDisplacementAndForce) {
  auto p = colonsim::jobs::parse_calibration_request(
      test_body(kGood, {{"displacement", "Stretch"}, {"force", "Stress"}},
                {{"displacement", "mm"}, {"force", "N"}}));
  EXPECT_TRUE(has_error(p.errors, "/tests/0/specimen/gauge_length_mm", "required"))
      << dump(p.errors);
  EXPECT_TRUE(has_error(p.errors, "/tests/0/specimen", "width_mm and thickness_mm"))
      << dump(p.errors);
}

TEST(CalibrationImport, RequestLevelErrors) {
  json body =
      test_body(kGood, {{"stretch", "Stretch"}, {"strain", "Stretch"}, {"stress", "Stress"}},
                {{"stress", "Pa"}});
  body["effects"] = json::array({"viscoelastic", "magic"});
  body["tests"][0]["mode"] = "torsion";
  body["options"] = {{"bounds", {{"c10_pa", json::array({1, 0})}}}, {"loss", "l7"}};
  auto p = colonsim::jobs::parse_calibration_request(body);
  EXPECT_TRUE(has_error(p.errors, "/effects/1", "must be one of")) << dump(p.errors);
  EXPECT_TRUE(has_error(p.errors, "/tests/0/mode", "uniaxial")) << dump(p.errors);
  EXPECT_TRUE(has_error(p.errors, "/tests/0/columns", "exactly one of displacement"))
      << dump(p.errors);
  EXPECT_TRUE(has_error(p.errors, "/options/bounds/c10_pa", "lower <= upper")) << dump(p.errors);
  EXPECT_TRUE(has_error(p.errors, "/options/loss", "huber")) << dump(p.errors);
  EXPECT_FALSE(colonsim::jobs::parse_calibration_request(json::array()).ok());
  EXPECT_TRUE(has_error(colonsim::jobs::parse_calibration_request(json::object()).errors, "/tests",
                        "required"));
}

TEST(CalibrationReport, RunPredictAndMaterialRoundTrip) {
  // he2019 uniaxial curve (noise-free): the report's material predicts it back.
  cal::Model he;
  std::string csv = "stretch;stress [kPa]\n";
  for (int i = 0; i <= 20; ++i) {
    const double l = 1.0 + 0.03 * i;
    const double p =
        cal::nominal_stress(he, l, cal::lateral_stretch(cal::Mode::uniaxial, l), false);
    std::string row = std::to_string(l) + ";" + std::to_string(p / 1e3) + "\n";
    for (char& c : row) {
      if (c == '.') c = ',';
    }
    csv += row;
  }
  json body = test_body(csv, {{"stretch", "stretch"}, {"stress", "stress"}}, json::object());
  body["effects"] = json::array();
  auto p = colonsim::jobs::parse_calibration_request(body);
  ASSERT_TRUE(p.ok()) << dump(p.errors);
  auto r = colonsim::jobs::run_calibration(p.request);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const json& rep = r.value();
  for (const char* k : {"base", "candidates", "selected_effect", "error_before_pa",
                        "error_after_pa", "improvement_factor", "material"}) {
    EXPECT_TRUE(rep.contains(k)) << k;
  }
  for (const char* k : {"params", "rmse_pa", "nrmse", "r2", "aic", "residual_diagnostics"}) {
    EXPECT_TRUE(rep["base"].contains(k)) << k;
  }
  EXPECT_EQ(rep["selected_effect"], "none");
  EXPECT_NEAR(rep["base"]["params"]["c11_pa"].get<double>(), 219.1e3, 219.1e3 * 1e-3);
  auto mat = colonsim::jobs::material_from_report(rep, "calibration:abc");
  ASSERT_TRUE(mat.has_value());
  EXPECT_EQ(mat->name, "calibration:abc");
  EXPECT_NEAR(mat->c01_pa, 42.8e3, 42.8e3 * 1e-3);
  auto pr = colonsim::jobs::predict(rep, {{"mode", "uniaxial"}, {"stretch", {1.0, 1.3, 1.6}}});
  ASSERT_TRUE(pr.ok()) << dump(pr.errors);
  const double expect =
      cal::nominal_stress(he, 1.6, cal::lateral_stretch(cal::Mode::uniaxial, 1.6), false);
  EXPECT_NEAR(pr.body["nominal_stress_pa"][2].get<double>(), expect, 1e-3 * expect);
  auto bad =
      colonsim::jobs::predict(rep, {{"mode", "twist"}, {"stretch", {1.0, -1.0}}, {"t_s", {0, 0}}});
  EXPECT_TRUE(has_error(bad.errors, "/mode", "uniaxial")) << dump(bad.errors);
  EXPECT_TRUE(has_error(bad.errors, "/stretch/1", "between")) << dump(bad.errors);
  EXPECT_TRUE(has_error(bad.errors, "/t_s/1", "increase")) << dump(bad.errors);
  auto none = colonsim::jobs::predict(json::object(), {{"mode", "uniaxial"}, {"stretch", {1.0}}});
  EXPECT_TRUE(has_error(none.errors, "", "material")) << dump(none.errors);
  EXPECT_TRUE(none.no_material);
  EXPECT_FALSE(bad.no_material);
  // A protocol that is not an object: the pointer to the whole document is "" (RFC 6901).
  auto not_object = colonsim::jobs::predict(rep, json::array());
  EXPECT_TRUE(has_error(not_object.errors, "", "object")) << dump(not_object.errors);
  EXPECT_FALSE(not_object.no_material);
}

// Checks: a predict protocol gets only its true errors: the length comparison needs both
// arrays parsed, and an empty stretch says so. (Old code: a false "/t_s must have as many
// entries as stretch" beside /stretch/1, and beside the empty stretch.)
TEST(CalibrationReport, PredictReportsOnlyTrueErrors) {
  const json rep = {{"material", {{"c10_pa", 1e3}, {"c01_pa", 4e4}, {"c11_pa", 2e5}}}};
  auto only = [](const std::vector<FieldError>& e, const std::string& pointer,
                 const std::string& text) { return e.size() == 1 && has_error(e, pointer, text); };
  auto p = colonsim::jobs::predict(
      rep, {{"mode", "uniaxial"}, {"t_s", {0, 1}}, {"stretch", json::array({1, "2"})}});
  EXPECT_TRUE(only(p.errors, "/stretch/1", "finite number")) << dump(p.errors);
  p = colonsim::jobs::predict(rep,
                              {{"mode", "uniaxial"}, {"t_s", {0, 1}}, {"stretch", json::array()}});
  EXPECT_TRUE(only(p.errors, "/stretch", "is empty")) << dump(p.errors);
  p = colonsim::jobs::predict(
      rep, {{"mode", "uniaxial"}, {"t_s", json::array({0, "x"})}, {"stretch", {1.0, 1.1, 1.2}}});
  EXPECT_TRUE(only(p.errors, "/t_s/1", "finite number")) << dump(p.errors);
  // True errors are all still reported: a length mismatch, and it beside a decreasing time.
  p = colonsim::jobs::predict(rep, {{"mode", "uniaxial"}, {"t_s", {0, 1}}, {"stretch", {1.0}}});
  EXPECT_TRUE(only(p.errors, "/t_s", "as many entries as stretch (2 against 1)")) << dump(p.errors);
  p = colonsim::jobs::predict(rep, {{"mode", "uniaxial"}, {"t_s", {1, 0}}, {"stretch", {1.0}}});
  EXPECT_TRUE(has_error(p.errors, "/t_s/1", "increase")) << dump(p.errors);
  EXPECT_TRUE(has_error(p.errors, "/t_s", "as many entries")) << dump(p.errors);
  EXPECT_TRUE(
      colonsim::jobs::predict(rep, {{"mode", "uniaxial"}, {"t_s", {0, 1}}, {"stretch", {1.0, 1.1}}})
          .ok());
}

namespace {

/// he2019 uniaxial stress (Pa) at λ = 1 + 0.05 i, i = 0..12, as "stretch,stress" rows.
std::string he_rows(double stretch_offset = 0.0, double stress_sign = 1.0, int copies = 1) {
  cal::Model he;
  std::string csv;
  for (int i = 0; i <= 12; ++i) {
    const double l = 1.0 + 0.05 * i;
    const double p =
        cal::nominal_stress(he, l, cal::lateral_stretch(cal::Mode::uniaxial, l), false);
    for (int k = 0; k < copies; ++k) {
      csv += std::to_string(l + stretch_offset) + "," + std::to_string(stress_sign * p) + "\n";
    }
  }
  return csv;
}

const json kStretchStress = {{"stretch", "stretch"}, {"stress", "stress"}};

}  // namespace

// Checks: orientation labels outside the vocabulary are refused with a pointer and the accepted
// values; synonyms map to the solver's fibre axis. (Old code: any string, "circ" substring.)
TEST(CalibrationImport, OrientationVocabulary) {
  const std::string csv = "stretch,stress\n" + he_rows();
  for (const char* bad : {"transverse", "90deg", "C", "quer"}) {
    auto p = colonsim::jobs::parse_calibration_request(
        test_body(csv, kStretchStress, {{"stress", "Pa"}}, {{"specimen", {{"orientation", bad}}}}));
    ASSERT_FALSE(p.ok()) << bad;
    EXPECT_TRUE(has_error(p.errors, "/tests/0/specimen/orientation", "longitudinal"))
        << dump(p.errors);
    EXPECT_TRUE(has_error(p.errors, "/tests/0/specimen/orientation", "hoop")) << dump(p.errors);
  }
  for (const auto& [label, axis] :
       std::vector<std::pair<std::string, std::string>>{{"longitudinal", "axial"},
                                                        {"Axial", "axial"},
                                                        {"hoop", "circumferential"},
                                                        {"circumferential", "circumferential"}}) {
    auto p = colonsim::jobs::parse_calibration_request(test_body(
        csv, kStretchStress, {{"stress", "Pa"}}, {{"specimen", {{"orientation", label}}}}));
    ASSERT_TRUE(p.ok()) << dump(p.errors);
    EXPECT_EQ(p.request.tests[0].orientation, axis) << label;
  }
  // A report whose anisotropy label is not in the vocabulary has no usable material.
  json rep = {{"material",
               {{"c10_pa", 1e3},
                {"c01_pa", 4e4},
                {"c11_pa", 2e5},
                {"effect", "anisotropy"},
                {"k1_pa", 5e3},
                {"k2", 1.0},
                {"fibre_orientation", "transverse"}}}};
  EXPECT_FALSE(colonsim::jobs::material_from_report(rep, "x").has_value());
  rep["material"]["fibre_orientation"] = "hoop";
  auto mat = colonsim::jobs::material_from_report(rep, "x");
  ASSERT_TRUE(mat.has_value());
  EXPECT_EQ(mat->fibre_axis, "circumferential");
  auto pr = colonsim::jobs::predict(
      rep, {{"mode", "uniaxial"}, {"stretch", {1.0, 1.2}}, {"orientation", "90deg"}});
  EXPECT_TRUE(has_error(pr.errors, "/orientation", "not a known orientation")) << dump(pr.errors);
}

// Checks: what no tension test can be is refused with a pointer to the column: all-zero and
// negative stress, strain values in a stretch column, constant stretch. (Old code: exit 0.)
TEST(CalibrationImport, ImpossibleTensionDataAreRefused) {
  auto parse = [](const std::string& rows) {
    return colonsim::jobs::parse_calibration_request(
        test_body("stretch,stress\n" + rows, kStretchStress, {{"stress", "Pa"}}));
  };
  std::string zero;
  for (int i = 0; i <= 12; ++i) zero += std::to_string(1.0 + 0.05 * i) + ",0\n";
  auto p = parse(zero);
  EXPECT_TRUE(has_error(p.errors, "/tests/0/columns/stress", "nowhere positive")) << dump(p.errors);
  p = parse(he_rows(0.0, -1.0));
  EXPECT_TRUE(has_error(p.errors, "/tests/0/columns/stress", "nowhere positive")) << dump(p.errors);
  p = parse(he_rows(-0.99));
  EXPECT_TRUE(has_error(p.errors, "/tests/0/columns/stretch", "never exceeds 1")) << dump(p.errors);
  std::string flat;
  for (int i = 0; i <= 12; ++i) flat += "1.2," + std::to_string(1000 + i) + "\n";
  p = parse(flat);
  EXPECT_TRUE(has_error(p.errors, "/tests/0/columns/stretch", "constant")) << dump(p.errors);
}

// Checks: percent strain declared as unit "1" (stretch up to 61) is refused at the strain
// column with a hint, while the same data declared in % is accepted. (Old code: fitted.)
TEST(CalibrationImport, StretchBeyondTwentyIsRefused) {
  std::string rows;
  for (int i = 0; i <= 12; ++i) {
    rows += std::to_string(5 * i) + "," + std::to_string(1000.0 * i * (1 + 0.1 * i)) + "\n";
  }
  const json cols = {{"strain", "strain"}, {"stress", "stress"}};
  auto p = colonsim::jobs::parse_calibration_request(
      test_body("strain,stress\n" + rows, cols, {{"strain", "1"}, {"stress", "Pa"}}));
  EXPECT_TRUE(has_error(p.errors, "/tests/0/columns/strain", "percent")) << dump(p.errors);
  p = colonsim::jobs::parse_calibration_request(
      test_body("strain,stress\n" + rows, cols, {{"strain", "%"}, {"stress", "Pa"}}));
  EXPECT_TRUE(p.errors.empty()) << dump(p.errors);
}

// Checks: a stretch beyond 20 that comes from a displacement names the gauge length and the
// displacement unit, with the largest displacement and L0, and says nothing of percent strain.
// (Old code: "is the strain in percent but declared as unit \"1\"?" with no strain column.)
TEST(CalibrationImport, StretchFromADisplacementNamesTheGaugeLengthAndTheUnit) {
  const std::string rows = "0,0,0\n0.5,1.5,0.25\n1,3,0.55\n1.5,4.5,0.9\n2,6,1.3\n2.5,7.5,1.8\n";
  const json cols = {{"time", "Zeit"}, {"displacement", "Weg"}, {"force", "Kraft"}};
  auto parse = [&](const std::string& csv, double gauge_mm, const std::string& unit) {
    return colonsim::jobs::parse_calibration_request(test_body(
        "Zeit,Weg,Kraft\n" + csv, cols, {{"time", "s"}, {"displacement", unit}, {"force", "N"}},
        {{"specimen", {{"gauge_length_mm", gauge_mm}, {"width_mm", 10}, {"thickness_mm", 2}}}}));
  };
  const std::string ptr = "/tests/0/columns/displacement";
  // Gauge length 0.03 mm for 30 mm: λ = 1 + 7.5/0.03 = 251.
  auto p = parse(rows, 0.03, "mm");
  EXPECT_TRUE(has_error(p.errors, ptr, "reaches 251")) << dump(p.errors);
  for (const char* what : {"/tests/0/specimen/gauge_length_mm", "/tests/0/units/displacement",
                           "largest displacement 7.5 mm on a gauge length of 0.03 mm"}) {
    EXPECT_TRUE(has_error(p.errors, ptr, what)) << what << "\n" << dump(p.errors);
  }
  EXPECT_FALSE(has_error(p.errors, ptr, "percent")) << dump(p.errors);
  // Millimetres declared as metres on a 30 mm specimen: λ = 1 + 7500/30 = 251.
  p = parse(rows, 30, "m");
  EXPECT_TRUE(has_error(p.errors, ptr, "displacement 7.5 m (7500 mm) on a gauge length of 30 mm"))
      << dump(p.errors);
  EXPECT_TRUE(has_error(p.errors, ptr, "/tests/0/units/displacement")) << dump(p.errors);
  EXPECT_FALSE(has_error(p.errors, ptr, "percent")) << dump(p.errors);
  // A compressive sign: the displacement is named, not a strain column.
  p = parse("0,0,0\n0.5,-1.5,0.25\n1,-3,0.55\n1.5,-4.5,0.9\n2,-6,1.3\n2.5,-7.5,1.8\n", 30, "mm");
  EXPECT_TRUE(has_error(p.errors, ptr, "largest displacement is 0 mm")) << dump(p.errors);
  EXPECT_FALSE(has_error(p.errors, ptr, "strain")) << dump(p.errors);
  // The same file with the right gauge length and unit is accepted.
  EXPECT_TRUE(parse(rows, 30, "mm").ok());
}

// Checks: a unit in the header that disagrees with "units" is an error, one that agrees is
// fine. (Old code: "units" silently won.)
TEST(CalibrationImport, HeaderUnitConflictIsAnError) {
  const std::string csv = "stretch,stress [kPa]\n" + he_rows();
  const json cols = {{"stretch", "stretch"}, {"stress", "stress [kPa]"}};
  auto p = colonsim::jobs::parse_calibration_request(test_body(csv, cols, {{"stress", "Pa"}}));
  EXPECT_TRUE(has_error(p.errors, "/tests/0/units/stress", "conflicts with the unit 'kPa'"))
      << dump(p.errors);
  p = colonsim::jobs::parse_calibration_request(test_body(csv, cols, {{"stress", "kPa"}}));
  EXPECT_TRUE(p.ok()) << dump(p.errors);
  p = colonsim::jobs::parse_calibration_request(test_body(csv, cols, json::object()));
  ASSERT_TRUE(p.ok()) << dump(p.errors);
  EXPECT_GT(p.request.tests[0].stress_pa.back(), 1e6);  // the Pa numbers read as kPa (×1e3)
}

// Checks: exact duplicate rows are collapsed to one each, with a warning that reaches the
// report. (Old code: each copy counted as an independent point.)
TEST(CalibrationImport, DuplicateRowsAreCollapsedWithAWarning) {
  json body =
      test_body("stretch,stress\n" + he_rows(0.0, 1.0, 3), kStretchStress, {{"stress", "Pa"}});
  body["effects"] = json::array();
  auto p = colonsim::jobs::parse_calibration_request(body);
  ASSERT_TRUE(p.ok()) << dump(p.errors);
  EXPECT_EQ(p.request.tests[0].stretch.size(), 13u);
  ASSERT_EQ(p.request.warnings.size(), 1u);
  EXPECT_NE(p.request.warnings[0].find("26 exact duplicate rows"), std::string::npos)
      << p.request.warnings[0];
  auto r = colonsim::jobs::run_calibration(p.request);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r.value()["base"]["n_points"], 13);
  ASSERT_TRUE(r.value()["warnings"].is_array());
  EXPECT_NE(r.value()["warnings"][0].get<std::string>().find("duplicate"), std::string::npos);
  EXPECT_EQ(r.value()["candidates_tried"], json::array());
  EXPECT_TRUE(r.value()["no_candidate_reason"].is_string());
  EXPECT_TRUE(r.value()["delivered_material_error_pa"].is_number());
  EXPECT_EQ(r.value()["residual_unexplained"], false);
}
