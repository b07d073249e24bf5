// calibration:<id> through the job store: a finished calibration's material resolves for a job,
// unless its report says the bounds, not the data, set it (a specimen given in metres fits
// c10_pa = c01_pa = 6e8, on the bounds; a job must not run with that material).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/store.hpp"

namespace fs = std::filesystem;
using namespace colonsim::jobs;
using nlohmann::json;

namespace {

struct TempDb {
  fs::path dir;
  std::string path;
  TempDb() {
    std::string t = (fs::temp_directory_path() / "colonsim-caljobs-XXXXXX").string();
    dir = mkdtemp(t.data());
    path = (dir / "jobs.db").string();
  }
  ~TempDb() { fs::remove_all(dir); }
};

/// A uniaxial test of the he2019 material on a 30 x 10 x 2 mm strip (displacement in mm, force
/// in N), or with every length in m but labelled mm (`metres`): stresses 10^6 too large.
json strip_request(bool metres) {
  constexpr double kC10 = 652.01, kC01 = 42.8e3, kC11 = 219.1e3;
  std::string csv = "time_s,disp,force_n\n";
  for (int i = 0; i <= 25; ++i) {
    const double l = 1.0 + 0.5 * i / 25.0;
    const double i1 = l * l + 2.0 / l, i2 = 2.0 * l + 1.0 / (l * l);
    const double p =
        2.0 * (l - 1.0 / (l * l)) * ((kC10 + kC11 * (i2 - 3.0)) + (kC01 + kC11 * (i1 - 3.0)) / l);
    const double d_mm = (l - 1.0) * 30.0;
    char row[96];
    std::snprintf(row, sizeof row, "%.2f,%.10g,%.10g\n", 0.1 * i, metres ? d_mm * 1e-3 : d_mm,
                  p * 20e-6);
    csv += row;
  }
  const double scale = metres ? 1e-3 : 1.0;
  return {
      {"tests",
       {{{"name", metres ? "metres" : "millimetres"},
         {"mode", "uniaxial"},
         {"specimen",
          {{"gauge_length_mm", 30 * scale}, {"width_mm", 10 * scale}, {"thickness_mm", 2 * scale}}},
         {"csv", csv},
         {"columns", {{"time", "time_s"}, {"displacement", "disp"}, {"force", "force_n"}}},
         {"units", {{"time", "s"}, {"displacement", "mm"}, {"force", "N"}}}}}},
      {"effects", "auto"}};
}

json calibrate(const json& request) {
  const auto parsed = parse_calibration_request(request);
  EXPECT_TRUE(parsed.ok()) << parsed.errors.front().pointer << ": "
                           << parsed.errors.front().message;
  auto report = run_calibration(parsed.request);
  EXPECT_TRUE(report) << report.error().message;
  return report ? report.value() : json();
}

/// Stores `report` as the result of a succeeded calibration job with `request`; its id.
JobId store_calibration(Store& store, const json& request, const json& report) {
  SubmitRequest r;
  r.kind = "calibration";
  r.spec = request;
  const JobId id = store.submit(r).id;
  const auto lease = store.claim("local", "w", {"calibration"}, 30);
  EXPECT_TRUE(lease && lease->id == id);
  EXPECT_TRUE(store.finish_succeeded(*lease, report));
  return id;
}

SpecParse job_with(Store& store, JobId calibration) {
  return parse_job_spec({{"scope", "UTC"},
                         {"beta_deg", 0},
                         {"material", "calibration:" + std::to_string(calibration)}},
                        make_calibration_resolver(store));
}

}  // namespace

/// The report of a fit pinned on its default MR3 upper bounds, as calibrate() writes it when the
/// bounds, not the data, set the base fit: the good strip's report with its base constants put
/// on the bounds it was fitted within and the solver's warning (calibrate.cpp, "ends on its
/// bounds"). The data guards refuse the inputs that used to produce one (a specimen in metres
/// labelled mm is a physical_range error: test_range_guards.cpp), so it is built here.
json pinned_report(const json& good) {
  json r = good;
  std::string pinned;
  for (const char* name : {"c10_pa", "c01_pa"}) {
    const double upper = r["mr3_bounds"][name][1].get<double>();
    r["base"]["params"][name] = upper;
    r["material"][name] = upper;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s%s = %g Pa", pinned.empty() ? "" : ", ", name, upper);
    pinned += buf;
  }
  r["warnings"] = json::array({"the base fit ends on its bounds (" + pinned +
                               "): check the units of stress and stretch; no candidate is "
                               "accepted against a base fit limited by its bounds"});
  return r;
}

TEST(CalibrationJobs, AFitThatEndsOnItsBoundsIsRefusedForAJob) {
  const json request = strip_request(false);
  const json good = calibrate(request);
  ASSERT_TRUE(good["mr3_bounds"].contains("c10_pa")) << good.dump(2);
  const json report = pinned_report(good);
  TempDb t;
  auto store = Store::open(t.path);
  const JobId id = store_calibration(*store, request, report);
  const auto r = job_with(*store, id);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].pointer, "/material");
  const std::string& m = r.errors[0].message;
  EXPECT_EQ(m.rfind("calibration:" + std::to_string(id) + " cannot be used: ", 0), 0u) << m;
  EXPECT_NE(m.find("the base fit ends on its bounds"), std::string::npos) << m;
  EXPECT_NE(m.find("check the units"), std::string::npos) << m;
  // What GET /calibrations/{id} shows as material_refusal: the same message.
  EXPECT_EQ(calibration_material_refusal(report, request, std::to_string(id)), m);
  // The same criterion without the warning (a report stored before it existed): the base MR3
  // constants on their default upper bounds.
  json old = report;
  old["warnings"] = json::array();
  EXPECT_NE(calibration_refusal(old, request).find("c10_pa = "), std::string::npos)
      << calibration_refusal(old, request);
  EXPECT_EQ(calibration_refusal(good, request), "");  // the same fit inside its bounds
  EXPECT_EQ(calibration_refusal(old), "");  // without the request its bounds are not known
  // Bounds the request set itself are the user's: not a refusal.
  json own = request;
  own["options"] = {{"bounds",
                     {{"c10_pa", good["mr3_bounds"]["c10_pa"]},
                      {"c01_pa", good["mr3_bounds"]["c01_pa"]},
                      {"c11_pa", good["mr3_bounds"]["c11_pa"]}}}};
  EXPECT_EQ(calibration_refusal(old, own), "");
}

// A report that is not refused still gets the material object's ranges: a material whose
// c10_pa is 6.5e8 (he2019 x 10^6, as bounds a user widened would let a fit reach) is beyond the
// 1e8 of a material object. The report is the good strip's with its material scaled so (the
// data guards now refuse the 5 GPa strip that produced one).
TEST(CalibrationJobs, AnAcceptedReportsMaterialMustBeInTheRangesOfAMaterialObject) {
  json request = strip_request(false);
  request["effects"] = json::array();
  json report = calibrate(request);
  for (const char* name : {"c10_pa", "c01_pa", "c11_pa"})
    report["material"][name] = report["material"][name].get<double>() * 1e6;
  report["material"]["c10_pa"] = 6.5e8;
  ASSERT_EQ(calibration_refusal(report, request), "") << report["warnings"].dump();
  TempDb t;
  auto store = Store::open(t.path);
  const JobId id = store_calibration(*store, request, report);
  const auto r = job_with(*store, id);
  ASSERT_FALSE(r.ok());
  for (const auto& e : r.errors) {
    EXPECT_EQ(e.pointer, "/material");
    EXPECT_NE(e.message.find("calibration:" + std::to_string(id)), std::string::npos) << e.message;
  }
  EXPECT_NE(r.errors[0].message.find("c10_pa = "), std::string::npos) << r.errors[0].message;
  EXPECT_NE(r.errors[0].message.find("must be between 0.0 and 100000000.0 Pa"), std::string::npos)
      << r.errors[0].message;
  // Not a calibration_refusal, yet refused: material_refusal carries the material's checks.
  std::string all;
  for (const auto& e : r.errors) all += (all.empty() ? "" : "; ") + e.message;
  EXPECT_EQ(calibration_material_refusal(report, request, std::to_string(id)), all);
}

TEST(CalibrationJobs, AGoodFitResolvesToItsMaterial) {
  const json request = strip_request(false);
  const json report = calibrate(request);
  ASSERT_EQ(calibration_refusal(report, request), "") << report["warnings"].dump();
  TempDb t;
  auto store = Store::open(t.path);
  const JobId id = store_calibration(*store, request, report);
  const auto r = job_with(*store, id);
  ASSERT_TRUE(r.ok()) << r.errors.front().message;
  EXPECT_EQ(r.spec.material.name, "calibration:" + std::to_string(id));
  EXPECT_EQ(r.spec.material.c01_pa, report["material"]["c01_pa"].get<double>());
  EXPECT_GT(r.spec.material.c01_pa, 1e3);  // a plausible fit (he2019: 42.8 kPa)
  EXPECT_EQ(calibration_material_refusal(report, request, std::to_string(id)), "");
  // An unknown id is still "no finished calibration".
  const auto unknown = job_with(*store, id + 100);
  ASSERT_EQ(unknown.errors.size(), 1u);
  EXPECT_NE(unknown.errors[0].message.find("no finished calibration"), std::string::npos);
}
