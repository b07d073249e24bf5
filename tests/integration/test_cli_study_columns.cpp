// `colonsim study`'s terminal tables have the study's own scopes as columns: a custom calibre
// (--scopes NAME=DIAMETER_MM) under its name, only the scopes that were run, each non-reference
// scope's difference from the reference (SDC when it is run, else the first scope), and the
// paper's value only beside a scope the paper gives one for ("—" at a β the paper does not
// have). Every printed number is table.json's (server/src/cli_study.cpp).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

/// Whitespace-separated words of one "|"-separated part of a table line.
std::vector<std::string> words(const std::string& part) {
  std::vector<std::string> out;
  std::istringstream in(part);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::vector<std::string> parts(const std::string& line) {
  std::vector<std::string> out;
  size_t a = 0;
  for (size_t b; (b = line.find('|', a)) != std::string::npos; a = b + 1)
    out.push_back(line.substr(a, b - a));
  out.push_back(line.substr(a));
  return out;
}

/// The header line after the table title that starts with `title`, and the rows under it.
struct Block {
  std::string head;
  std::vector<std::string> rows;
};
Block block(const std::vector<std::string>& lines, const std::string& title) {
  Block b;
  for (size_t i = 0; i < lines.size(); ++i)
    if (lines[i].rfind(title, 0) == 0 && i + 1 < lines.size()) {
      b.head = lines[i + 1];
      for (size_t k = i + 2; k < lines.size() && lines[k].find("°  |") != std::string::npos; ++k)
        b.rows.push_back(lines[k]);
      break;
    }
  return b;
}

/// A printed cell as table.json's number: "%.2f" (signed for a difference), "*" dropped.
std::string cell(const json& v, bool sign) {
  if (!v.is_number()) return "—";
  char buf[32];
  std::snprintf(buf, sizeof buf, sign ? "%+.2f" : "%.2f", v.get<double>());
  return buf;
}
std::string unstar(std::string w) {
  if (!w.empty() && w.back() == '*') w.pop_back();
  return w;
}

}  // namespace

TEST(StudyCliColumns, ACustomCalibreAndTheScopesRunAreTheColumns) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_columns";
  fs::remove_all(dir);
  // D10 (custom, 10 mm) and UTC against SDC at 0° (in the paper) and 15° (not in it).
  const auto o = colonsim::test_support::run_cli(
      "study he2019 --mesh coarse --end-time 0.02 --betas 0 15 --scopes D10=10 UTC SDC "
      "--workers 2 --out " +
      dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json t = read_json(dir / "table.json");
  ASSERT_EQ(t["rows"].size(), 2u) << t.dump();
  const auto lines = lines_of(o.stdout_text);
  EXPECT_EQ(o.stdout_text.find("nan"), std::string::npos) << o.stdout_text;

  // Table I: the scopes, their differences from SDC, the paper's UTC only (none for D10).
  const Block t1 = block(lines, "Table I:");
  auto hp = parts(t1.head);
  ASSERT_EQ(hp.size(), 4u) << t1.head;
  EXPECT_EQ(words(hp[1]), (std::vector<std::string>{"D10", "UTC", "SDC"})) << t1.head;
  EXPECT_EQ(words(hp[2]), (std::vector<std::string>{"D10-SDC", "UTC-SDC"})) << t1.head;
  EXPECT_EQ(words(hp[3]), (std::vector<std::string>{"paper", "UTC"})) << t1.head;
  ASSERT_EQ(t1.rows.size(), 2u) << o.stdout_text;
  for (size_t i = 0; i < 2; ++i) {
    const json& r = t["rows"][i];
    const auto rp = parts(t1.rows[i]);
    ASSERT_EQ(rp.size(), 4u) << t1.rows[i];
    const auto fin = words(rp[1]), dif = words(rp[2]), pap = words(rp[3]);
    ASSERT_EQ(fin.size(), 3u) << t1.rows[i];
    ASSERT_EQ(dif.size(), 2u) << t1.rows[i];
    ASSERT_EQ(pap.size(), 1u) << t1.rows[i];
    const char* names[] = {"D10", "UTC", "SDC"};
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(unstar(fin[k]), cell(r["final_deformation_mm"][names[k]], false)) << t1.rows[i];
    for (int k = 0; k < 2; ++k)
      EXPECT_EQ(unstar(dif[k]), cell(r["difference_mm"][names[k]], true)) << t1.rows[i];
    if (r["beta_deg"] == 0) {
      EXPECT_EQ(pap[0], "+3.7") << t1.rows[i];  // He, Bai & Zhou 2019, Table I: 0.37 cm
    } else {
      EXPECT_EQ(pap[0], "—") << t1.rows[i];
    }
  }
  // PDC was not run: no column of any table names it.
  for (const char* title : {"Table I:", "Run maximum", "At the drive stop", "Range of the final"})
    EXPECT_EQ(block(lines, title).head.find("PDC"), std::string::npos) << block(lines, title).head;
  // The other tables: the same columns, without the paper's.
  for (const char* title : {"Run maximum", "At the drive stop"}) {
    const Block b = block(lines, title);
    const auto p = parts(b.head);
    ASSERT_EQ(p.size(), 3u) << title << ": " << b.head;
    EXPECT_EQ(words(p[1]), (std::vector<std::string>{"D10", "UTC", "SDC"})) << b.head;
    EXPECT_EQ(words(p[2]), (std::vector<std::string>{"D10-SDC", "UTC-SDC"})) << b.head;
    ASSERT_EQ(b.rows.size(), 2u) << title;
    EXPECT_EQ(words(parts(b.rows[0])[1]).size(), 3u) << b.rows[0];
  }
  const Block range = block(lines, "Range of the final value");
  EXPECT_EQ(words(parts(range.head)[1]), (std::vector<std::string>{"D10", "UTC", "SDC"}))
      << range.head;
  ASSERT_EQ(range.rows.size(), 2u);
  EXPECT_EQ(unstar(words(parts(range.rows[0])[1])[0]),
            cell(t["rows"][0]["final_range_mm"]["D10"], false))
      << range.rows[0];
}

TEST(StudyCliColumns, WithoutTheSdcTheFirstScopeIsTheReference) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_columns_ref";
  fs::remove_all(dir);
  const auto o = colonsim::test_support::run_cli(
      "study he2019 --mesh coarse --end-time 0.02 --betas 30 --scopes PDC UTC --workers 2 --out " +
      dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json t = read_json(dir / "table.json");
  ASSERT_EQ(t["reference"], "PDC") << t.dump();
  const Block t1 = block(lines_of(o.stdout_text), "Table I:");
  const auto hp = parts(t1.head);
  ASSERT_EQ(hp.size(), 3u) << t1.head << "\n(no paper column: the paper compares with the SDC)";
  EXPECT_EQ(words(hp[1]), (std::vector<std::string>{"PDC", "UTC"})) << t1.head;
  EXPECT_EQ(words(hp[2]), (std::vector<std::string>{"UTC-PDC"})) << t1.head;
  ASSERT_EQ(t1.rows.size(), 1u);
  EXPECT_EQ(unstar(words(parts(t1.rows[0])[2])[0]),
            cell(t["rows"][0]["difference_mm"]["UTC"], true))
      << t1.rows[0];
  for (const char* title : {"Table I:", "Run maximum", "At the drive stop", "Range of the final"}) {
    const Block b = block(lines_of(o.stdout_text), title);
    EXPECT_EQ(b.head.find("SDC"), std::string::npos) << "SDC was not run: " << b.head;
  }
}
