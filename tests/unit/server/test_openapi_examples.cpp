// The OpenAPI document and the server's validation agree: every request example in
// api_schema/openapi.json is accepted, and every body in api_schema/invalid_examples.json is
// rejected with the listed JSON pointer. Also: every path of docs/api.md is documented.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/study.hpp"

using namespace colonsim::jobs;
using nlohmann::json;

namespace {

json load(const std::string& rel) {
  std::ifstream in(std::string(COLONSIM_SOURCE_DIR) + "/" + rel);
  std::stringstream ss;
  ss << in.rdbuf();
  return json::parse(ss.str());
}

std::vector<FieldError> validate(const std::string& path, const json& body) {
  if (path == "/jobs") return parse_job_spec(body).errors;
  if (path == "/studies") return parse_study_request(body).errors;
  if (path == "/calibrations") return parse_calibration_request(body).errors;
  ADD_FAILURE() << "no validator for " << path;
  return {};
}

std::string dump_errors(const std::vector<FieldError>& e) {
  std::string s;
  for (const auto& x : e) s += x.pointer + ": " + x.message + "; ";
  return s;
}

}  // namespace

TEST(OpenApi, EveryRequestExampleIsAccepted) {
  const json doc = load("api_schema/openapi.json");
  int n = 0;
  for (const auto& [path, item] : doc["paths"].items()) {
    for (const auto& [method, op] : item.items()) {
      // A prediction protocol is validated against a finished report (integration test).
      if (!op.contains("requestBody") || path.find("predict") != std::string::npos) continue;
      const json& media = op["requestBody"]["content"]["application/json"];
      ASSERT_TRUE(media.contains("examples")) << path;
      for (const auto& [name, ex] : media["examples"].items()) {
        const auto errors = validate(path, ex["value"]);
        EXPECT_TRUE(errors.empty()) << path << " example " << name << ": " << dump_errors(errors);
        ++n;
      }
    }
  }
  for (const auto& [schema, path] :
       std::vector<std::pair<std::string, std::string>>{{"JobSpec", "/jobs"},
                                                        {"StudyRequest", "/studies"},
                                                        {"CalibrationRequest", "/calibrations"}}) {
    for (const auto& ex : doc["components"]["schemas"][schema]["examples"]) {
      const auto errors = validate(path, ex);
      EXPECT_TRUE(errors.empty()) << schema << ": " << dump_errors(errors);
      ++n;
    }
  }
  EXPECT_GE(n, 12);
}

TEST(OpenApi, EveryInvalidExampleIsRejectedWithItsPointer) {
  const json cases = load("api_schema/invalid_examples.json");
  ASSERT_GE(cases.size(), 20u);
  for (const auto& c : cases) {
    const auto errors = validate(c["path"], c["body"]);
    bool found = false;
    for (const auto& e : errors) found = found || e.pointer == c["pointer"].get<std::string>();
    EXPECT_TRUE(found) << c["path"] << " " << c["body"].dump() << " wanted " << c["pointer"]
                       << ", got " << dump_errors(errors);
  }
}

TEST(OpenApi, SchemaBoundsMatchTheValidator) {
  // The schema's minimum/maximum for beta_deg and the preset scope diameter bounds are the
  // validator's: values just inside pass, just outside fail.
  const json doc = load("api_schema/openapi.json");
  const json& beta = doc["components"]["schemas"]["JobSpec"]["properties"]["beta_deg"];
  const double lo = beta["minimum"], hi = beta["maximum"];
  auto body = [](double b) {
    return json{{"scope", "UTC"}, {"beta_deg", b}, {"material", "he2019"}};
  };
  EXPECT_TRUE(parse_job_spec(body(lo)).ok());
  EXPECT_TRUE(parse_job_spec(body(hi)).ok());
  EXPECT_FALSE(parse_job_spec(body(hi + 1e-9)).ok());
  EXPECT_FALSE(parse_job_spec(body(lo - 1e-9)).ok());
  const json& d = doc["components"]["schemas"]["JobSpec"]["properties"]["scope"]["oneOf"][1]
                     ["properties"]["diameter_mm"];
  auto scope = [](double mm) {
    return json{{"scope", {{"diameter_mm", mm}}}, {"beta_deg", 0}, {"material", "he2019"}};
  };
  EXPECT_TRUE(parse_job_spec(scope(d["minimum"])).ok());
  EXPECT_TRUE(parse_job_spec(scope(d["maximum"])).ok());
  EXPECT_FALSE(parse_job_spec(scope(d["maximum"].get<double>() * 1.001)).ok());
}

TEST(OpenApi, DocumentsEveryPathOfTheInterfaceContract) {
  const json doc = load("api_schema/openapi.json");
  EXPECT_EQ(doc["openapi"], "3.1.0");
  for (const char* p : {"/jobs", "/jobs/{id}", "/jobs/{id}/cancel", "/jobs/{id}/events",
                        "/jobs/{id}/result", "/jobs/{id}/energies", "/jobs/{id}/deformation",
                        "/jobs/{id}/mesh", "/jobs/{id}/frames", "/studies", "/studies/{id}",
                        "/studies/{id}/table", "/health", "/version", "/openapi.json", "/metrics"})
    EXPECT_TRUE(doc["paths"].contains(p)) << p;
}

// GET /jobs lists calibration jobs too: Job.spec is a JobSpec or a CalibrationRequest, chosen by
// the job's kind.
TEST(OpenApi, JobSpecSchemaFollowsTheJobsKind) {
  const json doc = load("api_schema/openapi.json");
  const json& job = doc["components"]["schemas"]["Job"];
  const json one_of = job["properties"]["spec"]["oneOf"];
  EXPECT_EQ(one_of, json::parse(R"([{"$ref": "#/components/schemas/JobSpec"},
                                    {"$ref": "#/components/schemas/CalibrationRequest"}])"));
  ASSERT_TRUE(job.contains("allOf")) << job.dump();
  const json& rule = job["allOf"][0];
  EXPECT_EQ(rule["if"]["properties"]["kind"]["const"], "calibration");
  EXPECT_EQ(rule["then"]["properties"]["spec"]["$ref"], "#/components/schemas/CalibrationRequest");
  EXPECT_EQ(rule["else"]["properties"]["spec"]["$ref"], "#/components/schemas/JobSpec");
  // A stored calibration spec is not a JobSpec and a job spec is not a CalibrationRequest, so
  // oneOf picks exactly one: JobSpec allows no other field, CalibrationRequest needs "tests".
  const json& spec = doc["components"]["schemas"]["JobSpec"];
  EXPECT_EQ(spec["additionalProperties"], false);
  EXPECT_FALSE(spec["properties"].contains("tests"));
  const json req = doc["components"]["schemas"]["CalibrationRequest"]["required"];
  EXPECT_NE(std::find(req.begin(), req.end(), "tests"), req.end());
}

// The daemon refuses chunked bodies with 411 on every route (api.cpp): each POST says so.
TEST(OpenApi, EveryPostDocumentsLengthRequired) {
  const json doc = load("api_schema/openapi.json");
  int n = 0;
  for (const auto& [path, item] : doc["paths"].items()) {
    if (!item.contains("post")) continue;
    EXPECT_TRUE(item["post"]["responses"].contains("411")) << path;
    ++n;
  }
  EXPECT_GE(n, 6);
}

// StudyRequest.material has the effect fields of JobSpec's (effect, k1_pa, prony_*, ...), so the
// schema takes every study the server takes (e.g. one with "effect": "strain_stiffening"): the
// two share one Material schema, and every other field a study passes
// to its jobs is the job spec's own. The /studies example "calibrated_effect" carries such a
// material: EveryRequestExampleIsAccepted runs it through the server, the lint
// (tests/integration/openapi_lint.test.sh, warnings fail) through the schema.
TEST(OpenApi, AStudyTakesTheJobSpecsMaterialSchema) {
  const json doc = load("api_schema/openapi.json");
  const json& schemas = doc["components"]["schemas"];
  const json ref = {{"$ref", "#/components/schemas/Material"}};
  EXPECT_EQ(schemas["JobSpec"]["properties"]["material"], ref);
  EXPECT_EQ(schemas["StudyRequest"]["properties"]["material"], ref);
  const json& object = schemas["Material"]["oneOf"][2]["properties"];
  for (const char* k : {"effect", "k1_pa", "k2", "jm", "prony_g", "prony_tau_s", "mullins_r",
                        "mullins_m_pa", "fibre_axis", "stiffening_form"})
    EXPECT_TRUE(object.contains(k)) << k;
  for (const auto& [key, schema] : schemas["JobSpec"]["properties"].items()) {
    if (!schemas["StudyRequest"]["properties"].contains(key)) continue;
    EXPECT_EQ(schemas["StudyRequest"]["properties"][key], schema) << key;
  }
  const json& example = doc["paths"]["/studies"]["post"]["requestBody"]["content"]
                           ["application/json"]["examples"]["calibrated_effect"]["value"];
  EXPECT_EQ(example["material"]["effect"], "strain_stiffening");
  const auto parsed = parse_study_request(example);
  EXPECT_TRUE(parsed.ok()) << dump_errors(parsed.errors);
}
