// colon.ascending_end at the job boundary: default "open", "closed" reaches the solver's
// ColonSpec, anything else is a 422 at /colon/ascending_end, and the resolved spec carries it.
#include <gtest/gtest.h>

#include <string>

#include "colonsim/jobs/spec.hpp"

using colonsim::jobs::parse_job_spec;
using colonsim::jobs::resolved_spec_to_json;
using colonsim::jobs::spec_to_json;
using nlohmann::json;

namespace {

json body_with_end(const json& end) {
  json b = {{"scope", "SDC"}, {"beta_deg", 0}, {"material", "he2019"}, {"mesh", "coarse"}};
  b["colon"]["ascending_end"] = end;
  return b;
}

bool only_pointer(const colonsim::jobs::SpecParse& r, const std::string& p) {
  if (r.errors.size() != 1) return false;
  return r.errors.front().pointer == p;
}

}  // namespace

TEST(AscendingEndSpec, DefaultIsOpen) {
  const auto r = parse_job_spec(json{{"scope", "UTC"}, {"beta_deg", 0}, {"material", "he2019"}});
  ASSERT_TRUE(r.ok()) << r.errors.front().message;
  EXPECT_EQ(r.spec.colon.ascending_end, "open");
  EXPECT_EQ(resolved_spec_to_json(r.spec)["colon"]["ascending_end"], "open");
}

TEST(AscendingEndSpec, ClosedReachesTheSolverAndRoundTrips) {
  const auto r = parse_job_spec(body_with_end("closed"));
  ASSERT_TRUE(r.ok()) << r.errors.front().pointer << " " << r.errors.front().message;
  EXPECT_EQ(r.spec.colon.ascending_end, "closed");
  // The other colon fields keep their defaults.
  EXPECT_DOUBLE_EQ(r.spec.colon.inner_diameter_m, 0.05);
  const json resolved = resolved_spec_to_json(r.spec);
  EXPECT_EQ(resolved["colon"]["ascending_end"], "closed");
  EXPECT_EQ(spec_to_json(r.spec)["colon"]["ascending_end"], "closed");
  const auto again = parse_job_spec(resolved);  // as colonsim run --spec reads it
  ASSERT_TRUE(again.ok()) << again.errors.front().pointer << " " << again.errors.front().message;
  EXPECT_EQ(again.spec.colon.ascending_end, "closed");
  EXPECT_EQ(resolved_spec_to_json(again.spec), resolved);
  const auto open = parse_job_spec(body_with_end("open"));
  ASSERT_TRUE(open.ok());
  EXPECT_EQ(open.spec.colon.ascending_end, "open");
}

TEST(AscendingEndSpec, AnythingElseIsRefusedAtItsPointer) {
  for (const json& bad : {json("cecum"), json("Closed"), json(""), json(true), json(1),
                          json(nullptr), json::array({"closed"}), json::object()}) {
    const auto r = parse_job_spec(body_with_end(bad));
    EXPECT_FALSE(r.ok()) << bad.dump();
    EXPECT_TRUE(only_pointer(r, "/colon/ascending_end")) << bad.dump();
    if (!r.errors.empty()) {
      EXPECT_NE(r.errors.front().message.find("\"open\" or \"closed\""), std::string::npos)
          << r.errors.front().message;
    }
  }
}
