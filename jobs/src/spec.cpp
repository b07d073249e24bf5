#include "colonsim/jobs/spec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <numbers>
#include <set>

#include "colonsim/calibration.hpp"
#include "colonsim/calibration_shell.hpp"
#include "colonsim/geometry.hpp"
#include "colonsim/motion.hpp"

namespace colonsim::jobs {

namespace {

using nlohmann::json;

constexpr double kMm = 1e-3;  // m per mm
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kMassScalingDtPerM = 2e-5 / 8e-3;  // s per m of element size
constexpr double kMaxMassScalingDtS = 1e-4;         // s, largest numerics.mass_scaling_dt_s
constexpr double kMaxAddedMassFraction = 10.0;      // 1, largest numerics.max_added_mass_fraction

/// Collects errors while reading one JSON object.
class Reader {
 public:
  Reader(const json& obj, std::string base, std::vector<FieldError>& errors)
      : obj_(obj), base_(std::move(base)), errors_(errors) {}

  /// Reports members not in `allowed`.
  void reject_unknown(const std::set<std::string>& allowed) {
    for (auto it = obj_.begin(); it != obj_.end(); ++it) {
      if (!allowed.count(it.key())) error(it.key(), "unknown field");
    }
  }

  /// Reads a finite number in [lo, hi] into `out` (scaled by `scale`) when present.
  bool number(const std::string& key, double lo, double hi, double scale, double& out,
              bool required = false) {
    if (!obj_.contains(key)) {
      if (required) error(key, "is required");
      return false;
    }
    const json& v = obj_.at(key);
    if (!v.is_number()) {
      error(key, "must be a number");
      return false;
    }
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi) {
      error(key, "must be between " + fmt(lo) + " and " + fmt(hi) + unit_of(key));
      return false;
    }
    out = d * scale;
    return true;
  }

  void error(const std::string& key, const std::string& message) {
    errors_.push_back({base_ + "/" + escape(key), message});
  }

  [[nodiscard]] std::string pointer(const std::string& key) const {
    return base_ + "/" + escape(key);
  }

  static std::string escape(const std::string& key) {
    std::string out;
    for (char c : key) {
      if (c == '~')
        out += "~0";
      else if (c == '/')
        out += "~1";
      else
        out += c;
    }
    return out;
  }

  static std::string fmt(double d) {
    json j = d;
    return j.dump();
  }

  /// " mm", " Pa", ... from the unit suffix of a field name; "" for a field without a unit.
  static std::string unit_of(const std::string& key) {
    static const std::pair<std::string_view, std::string_view> suffixes[] = {
        {"_mm_s", " mm/s"}, {"_kg_m3", " kg/m^3"}, {"_per_s", " 1/s"}, {"_mm", " mm"},
        {"_pa", " Pa"},     {"_deg", " deg"},      {"_s", " s"}};
    for (const auto& [suffix, unit] : suffixes)
      if (key.size() > suffix.size() && key.ends_with(suffix)) return std::string(unit);
    return "";
  }

 private:
  const json& obj_;
  std::string base_;
  std::vector<FieldError>& errors_;
};

void parse_scope(const json& v, ScopeSpec& out, std::vector<FieldError>& errors) {
  if (v.is_string()) {
    auto p = scope_preset(v.get<std::string>());
    if (p)
      out = *p;
    else
      errors.push_back({"/scope", "unknown scope preset; use UTC, PDC, SDC or an object"});
    return;
  }
  if (!v.is_object()) {
    errors.push_back({"/scope", "must be a preset name or an object"});
    return;
  }
  out = *scope_preset("SDC");
  out.name = "custom";
  Reader r(v, "/scope", errors);
  r.reject_unknown(
      {"diameter_mm", "length_mm", "youngs_modulus_pa", "poisson_ratio", "density_kg_m3"});
  r.number("diameter_mm", 2.0, 30.0, kMm, out.diameter_m, true);
  r.number("length_mm", 100.0, 2000.0, kMm, out.length_m);
  r.number("youngs_modulus_pa", 1e3, 1e11, 1.0, out.youngs_modulus_pa);
  r.number("poisson_ratio", 0.0, 0.49, 1.0, out.poisson_ratio);
  r.number("density_kg_m3", 100.0, 20000.0, 1.0, out.density_kg_m3);
}

/// The effects of a calibrated material (the fields of a calibration report's "material",
/// docs/calibration.md §7), so a job body or a Slurm spec file can carry them: "effects", the
/// chain as a list in its order, or "effect", one name or a report's chain "a+b" (the one-effect
/// form older clients send). Given both, they must name the same chain.
void parse_material_effect(const json& v, Reader& r, MaterialSpec& out,
                           std::vector<FieldError>& errors) {
  static const std::set<std::string> kEffects = {"viscoelastic", "strain_stiffening", "mullins",
                                                 "anisotropy"};
  static const char* kEffectsText = "viscoelastic, strain_stiffening, mullins or anisotropy";
  // The chain. ok: every name given parsed (otherwise the parameter checks below would add
  // errors that only repeat this one).
  bool ok = true;
  std::vector<std::string> from_effect, from_list;
  if (v.contains("effect")) {
    const json& e = v.at("effect");
    if (e.is_string() && e.get<std::string>() != "none") {
      std::string rest = e.get<std::string>();
      for (std::size_t at = 0;; rest = rest.substr(at + 1)) {
        at = rest.find('+');
        from_effect.push_back(rest.substr(0, at));
        if (at == std::string::npos) break;
      }
    }
    bool known = e.is_string();
    for (const auto& name : from_effect) known = known && kEffects.count(name) > 0;
    if (!known) {
      r.error("effect", std::string("must be none, ") + kEffectsText +
                            ", or a chain of them joined by + (viscoelastic+strain_stiffening)");
      ok = false;
    }
  }
  if (v.contains("effects")) {
    const json& l = v.at("effects");
    if (!l.is_array() || l.size() > 4) {
      r.error("effects", "must be an array of at most 4 effect names");
      ok = false;
    } else {
      for (std::size_t i = 0; i < l.size(); ++i) {
        if (!l[i].is_string() || !kEffects.count(l[i].get<std::string>())) {
          errors.push_back({r.pointer("effects") + "/" + std::to_string(i),
                            std::string("must be one of ") + kEffectsText});
          ok = false;
        } else {
          from_list.push_back(l[i].get<std::string>());
        }
      }
    }
  }
  if (ok && v.contains("effect") && v.contains("effects") && from_effect != from_list) {
    r.error("effects", "names the chain \"" + effect_chain_name(from_list) +
                           "\", \"effect\" the chain \"" + effect_chain_name(from_effect) +
                           "\": give one of them, or the same");
    ok = false;
  }
  const std::vector<std::string>& chain = v.contains("effects") ? from_list : from_effect;
  const char* chain_key = v.contains("effects") ? "effects" : "effect";
  auto in_chain = [&](const std::string& e) {
    return std::find(chain.begin(), chain.end(), e) != chain.end();
  };
  if (ok) {
    for (std::size_t i = 0; i < chain.size(); ++i) {
      if (std::find(chain.begin(), chain.begin() + static_cast<std::ptrdiff_t>(i), chain[i]) !=
          chain.begin() + static_cast<std::ptrdiff_t>(i)) {
        r.error(chain_key, "names " + chain[i] + " twice");
        ok = false;
      }
    }
    if (in_chain("strain_stiffening") && in_chain("anisotropy")) {
      r.error(chain_key, "strain_stiffening and anisotropy share k1_pa and k2: not both");
      ok = false;
    }
  }
  if (!ok) return;
  // An effect parameter without its effect would be dropped silently (the run would lack the
  // effect), so it is an error at its own pointer.
  static const std::map<std::string, std::vector<std::string>> effects_of_param = {
      {"prony_g", {"viscoelastic"}},
      {"prony_tau_s", {"viscoelastic"}},
      {"k1_pa", {"strain_stiffening", "anisotropy"}},
      {"k2", {"strain_stiffening", "anisotropy"}},
      {"jm", {"strain_stiffening"}},
      {"stiffening_form", {"strain_stiffening"}},
      {"fibre_axis", {"anisotropy"}},
      {"fibre_orientation", {"anisotropy"}},
      {"mullins_r", {"mullins"}},
      {"mullins_m_pa", {"mullins"}}};
  const bool declared = v.contains("effect") || v.contains("effects");
  for (const auto& [key, effects] : effects_of_param) {
    if (!v.contains(key) || std::any_of(effects.begin(), effects.end(), in_chain)) continue;
    std::string need = "\"effect\": \"" + effects[0] + "\"";
    if (effects.size() > 1) need += " or \"" + effects[1] + "\"";
    r.error(key, "belongs to " + need +
                     (declared ? ", not \"" + effect_chain_name(chain) + "\""
                               : "; the material has no effect"));
  }
  out.effects = chain;
  auto array = [&](const char* key, double lo, bool lo_open, double hi, std::vector<double>& a) {
    a.clear();
    if (!v.contains(key)) return r.error(key, "is required for effect viscoelastic");
    const json& x = v.at(key);
    if (!x.is_array() || x.empty() || x.size() > 16)
      return r.error(key, "must be an array of 1 to 16 numbers");
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double xi = x[i].is_number() ? x[i].get<double>() : std::nan("");
      if (!std::isfinite(xi) || xi < lo || (lo_open && xi == lo) || xi > hi) {
        a.clear();
        errors.push_back({r.pointer(key) + "/" + std::to_string(i),
                          std::string("must be a number in ") + (lo_open ? "(" : "[") +
                              Reader::fmt(lo) + ", " + Reader::fmt(hi) + "]" +
                              Reader::unit_of(key)});
        return;
      }
      a.push_back(x[i].get<double>());
    }
  };
  if (in_chain("viscoelastic")) {
    array("prony_g", 0.0, false, 1.0, out.prony_g);  // a fit may pin one term at 0
    array("prony_tau_s", 0.0, true, 1e6, out.prony_tau_s);
    double sum = 0.0;
    for (double g : out.prony_g) sum += g;
    if (!out.prony_g.empty() && sum >= 1.0) r.error("prony_g", "the fractions must sum to < 1");
    if (!out.prony_g.empty() && !out.prony_tau_s.empty() &&
        out.prony_g.size() != out.prony_tau_s.size())
      r.error("prony_tau_s", "must have as many entries as prony_g");
  }
  const bool stiffening = in_chain("strain_stiffening"), fibre = in_chain("anisotropy");
  if (stiffening || fibre) {
    r.number("k1_pa", 0.0, 1e12, 1.0, out.k1_pa, true);  // the fit bounds reach 20 p_max / x_max
    r.number("k2", 0.0, 1e6, 1.0, out.k2, true);         // and 20 / x_max^2
    if (stiffening) r.number("jm", 0.0, 1e4, 1.0, out.jm);
    if (v.contains("stiffening_form")) {
      const json& f = v.at("stiffening_form");
      const bool gent = f == "gent";
      if (!(f == "exponential" || gent))
        r.error("stiffening_form", "must be exponential or gent");
      else if (gent != (out.jm > 0.0))
        r.error("stiffening_form", "gent needs jm > 0, exponential needs jm = 0");
    }
    if (fibre) {
      if (!v.contains("fibre_axis"))
        r.error("fibre_axis", "is required for effect anisotropy");
      else if (!(v.at("fibre_axis") == "axial" || v.at("fibre_axis") == "circumferential"))
        r.error("fibre_axis", "must be axial or circumferential");
      else
        out.fibre_axis = v.at("fibre_axis").get<std::string>();
    }
  }
  if (in_chain("mullins")) {
    r.number("mullins_r", 1.0, 1e3, 1.0, out.mullins_r, true);  // Ogden-Roxburgh needs r >= 1
    r.number("mullins_m_pa", 1e-6, 1e9, 1.0, out.mullins_m_pa, true);
  }
}

void parse_material(const json& v, MaterialSpec& out, std::vector<FieldError>& errors,
                    const CalibrationResolver& resolver) {
  if (v.is_string()) {
    const auto name = v.get<std::string>();
    if (auto p = material_preset(name)) {
      out = *p;
    } else if (name.rfind("calibration:", 0) == 0) {
      // The id is decimal digits, as in a report's material_name; leading zeros name the same
      // calibration (as in /calibrations/042) and are dropped, so the stored spec says
      // calibration:42. A sign, a space or anything else is refused here, by the API and by
      // colonsim run alike, before any lookup.
      std::string id = name.substr(12);
      if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos) {
        errors.push_back({"/material", "\"" + name +
                                           "\": the id after calibration: must be decimal "
                                           "digits only, as in calibration:42"});
        return;
      }
      id.erase(0, std::min(id.find_first_not_of('0'), id.size() - 1));
      const std::string label = "calibration:" + id;
      const CalibrationLookup m = resolver ? resolver(id) : CalibrationLookup{};
      if (!m.refusal.empty()) {
        errors.push_back({"/material", label + " cannot be used: " + m.refusal});
      } else if (m.material) {
        // The checks of the object the Slurm executor writes out for it (colonsim run applies
        // them), so a calibration runs locally exactly when it would run on the cluster.
        auto bad = check_resolved_material(*m.material, label);
        if (bad.empty())
          out = *m.material;
        else
          errors.insert(errors.end(), bad.begin(), bad.end());
      } else if (!resolver) {  // the CLI: no job store to look the id up in
        errors.push_back({"/material", label + " names a calibration of the daemon; here give the "
                                               "report's \"material\" object instead"});
      } else {
        errors.push_back({"/material", "no finished calibration with id '" + id + "'"});
      }
    } else {
      errors.push_back({"/material",
                        "unknown material set; use he2019, he2019-initial, "
                        "calibration:<id> or an object"});
    }
    return;
  }
  if (!v.is_object()) {
    errors.push_back({"/material", "must be a material set name or an object"});
    return;
  }
  out = *material_preset("he2019");
  out.name = "custom";
  Reader r(v, "/material", errors);
  const std::string model =
      v.contains("model") && v.at("model").is_string() ? v.at("model").get<std::string>() : "";
  if (v.contains("model") && !calibration::is_base_model(model)) {
    std::string names;
    for (const auto& n : calibration::base_model_names()) names += (names.empty() ? "" : ", ") + n;
    r.error("model", "must be one of " + names);
    return;
  }
  std::set<std::string> allowed = {
      "model",     "density_kg_m3",   "effect",     "effects",
      "prony_g",   "prony_tau_s",     "k1_pa",      "k2",
      "jm",        "stiffening_form", "fibre_axis", "fibre_orientation",
      "mullins_r", "mullins_m_pa"};
  if (model.empty() || model == "mooney-rivlin-3") {
    allowed.insert({"c10_pa", "c01_pa", "c11_pa"});
    r.reject_unknown(allowed);
    const bool c10 = r.number("c10_pa", 0.0, 1e8, 1.0, out.c10_pa, true);
    const bool c01 = r.number("c01_pa", 0.0, 1e8, 1.0, out.c01_pa, true);
    r.number("c11_pa", 0.0, 1e9, 1.0, out.c11_pa, true);
    r.number("density_kg_m3", 100.0, 20000.0, 1.0, out.density_kg_m3);
    parse_material_effect(v, r, out, errors);
    // The small-strain modulus E0 = 6 (C10 + C01): positive, and not so small that the constants
    // were evidently typed in MPa (he2019 in MPa gives 0.26 Pa and a colon that offers no
    // resistance; the run "succeeds").
    const double e0 = 6.0 * (out.c10_pa + out.c01_pa);
    if (c10 && c01 && e0 <= 0.0) {
      errors.push_back(
          {"/material/c10_pa", "c10_pa + c01_pa must be positive (initial modulus 6(C10+C01))"});
    } else if (c10 && c01 && e0 < kMinSmallStrainModulusPa) {
      char msg[320];
      std::snprintf(msg, sizeof msg,
                    "the small-strain modulus 6(c10_pa + c01_pa) = %.3g Pa is below %g Pa: the "
                    "constants look like MPa; the fields are in Pa (he2019 is c10_pa 652.01, "
                    "c01_pa 42800, c11_pa 219100)",
                    e0, kMinSmallStrainModulusPa);
      errors.push_back({"/material/c10_pa", msg});
    }
    return;
  }
  // The other base models (docs/api.md "material"): their constants by the names of
  // calibration::base_parameters, SI (Pa, 1) except the HGO fibre angle, in degrees.
  out.model = model;
  out.c10_pa = out.c01_pa = out.c11_pa = 0.0;
  const auto params = calibration::base_parameters(model);
  for (const auto& [name, unit] : params)
    allowed.insert(name == "fibre_angle_rad" ? "fibre_angle_deg" : name);
  r.reject_unknown(allowed);
  r.number("density_kg_m3", 100.0, 20000.0, 1.0, out.density_kg_m3);
  out.base_params.assign(params.size(), 0.0);
  bool all = true;
  for (std::size_t i = 0; i < params.size(); ++i) {
    const std::string& name = params[i].first;
    double lo = 0.0, hi = 1e9;
    if (name == "c20_pa") lo = -1e9;  // Yeoh's C20 is often negative
    if (name.rfind("alpha", 0) == 0) lo = -100.0, hi = 100.0;
    if (name == "jm_gent") lo = 1e-3, hi = 1e4;
    if (name == "k2_fibre") hi = 1e6;
    if (name == "k1_fibre_pa") hi = 1e12;
    if (name == "fibre_angle_rad") {
      all &= r.number("fibre_angle_deg", -90.0, 90.0, kDeg, out.base_params[i], true);
      continue;
    }
    const bool ok = r.number(name, lo, hi, 1.0, out.base_params[i], true);
    all &= ok;
    if (ok && name.rfind("alpha", 0) == 0 && std::abs(out.base_params[i]) < 0.01) {
      r.error(name, "must be at least 0.01 in magnitude (the Ogden form is singular at 0)");
      all = false;
    }
  }
  // The shell's effect materials add their terms to the MR3 membrane, whose bending follows the
  // MR3 stretch ratio (colonsim/material_effects.hpp); the other base models have neither.
  const std::string why_not =
      "material effects run in the shell on a mooney-rivlin-3 base only (the effect material "
      "adds its terms to the MR3 membrane), not on " +
      model + ": calibrate with base_model mooney-rivlin-3 to use the effect, or use " + model +
      " without effects (docs/calibration.md §7)";
  if (v.contains("effect") && v.at("effect") != "none") {
    r.error("effect", why_not);
    return;
  }
  if (v.contains("effects") && !(v.at("effects").is_array() && v.at("effects").empty())) {
    r.error("effects", why_not);
    return;
  }
  parse_material_effect(v, r, out, errors);
  if (!all) return;
  const double e0 = calibration::small_strain_modulus_pa(out);
  if (!(e0 > 0.0)) {
    errors.push_back(
        {r.pointer(params[0].first), "the small-strain modulus of " + model + " must be positive"});
  } else if (e0 < kMinSmallStrainModulusPa) {
    char msg[320];
    std::snprintf(msg, sizeof msg,
                  "the small-strain modulus of %s is %.3g Pa, below %g Pa: the constants look "
                  "like MPa; the fields are in Pa",
                  model.c_str(), e0, kMinSmallStrainModulusPa);
    errors.push_back({r.pointer(params[0].first), msg});
  }
}

}  // namespace

std::vector<FieldError> check_resolved_material(const MaterialSpec& material,
                                                const std::string& name) {
  const json object = material_to_json(material);
  MaterialSpec parsed;
  std::vector<FieldError> found;
  parse_material(object, parsed, found, {});
  std::vector<FieldError> out;
  for (const auto& e : found) {
    // "/material/c10_pa" -> "c10_pa = 600000000.0"; "/material/prony_g/0" -> "prony_g/0 = 1.5"
    std::string field = e.pointer.size() > 10 ? e.pointer.substr(10) : std::string();
    if (!field.empty()) {
      const json::json_pointer at("/" + field);
      if (object.contains(at)) field += " = " + object.at(at).dump();
      field += ": ";
    }
    std::string message = name;
    message += "'s material fails the checks of a material object: ";
    message += field;
    message += e.message;
    out.push_back({"/material", std::move(message)});
  }
  return out;
}

std::optional<ScopeSpec> scope_preset(const std::string& name) {
  ScopeSpec s;
  s.name = name;
  if (name == "UTC")
    s.diameter_m = 9.2e-3;
  else if (name == "PDC")
    s.diameter_m = 11.1e-3;
  else if (name == "SDC")
    s.diameter_m = 13.3e-3;
  else
    return std::nullopt;
  return s;
}

std::optional<MaterialSpec> material_preset(const std::string& name) {
  MaterialSpec m;
  m.name = name;
  if (name == "he2019") {
    m.c10_pa = 652.01;
    m.c01_pa = 42.8e3;
    m.c11_pa = 219.1e3;
  } else if (name == "he2019-initial") {
    m.c10_pa = 0.03e6;
    m.c01_pa = 0.03e6;
    m.c11_pa = 1.25e6;
  } else {
    return std::nullopt;
  }
  return m;
}

std::optional<double> mesh_preset_size_m(const std::string& name) {
  if (name == "coarse") return 8e-3;
  if (name == "default") return 5e-3;
  if (name == "fine") return 3e-3;
  return std::nullopt;
}

std::vector<MotionPoint> default_motion() {
  // Push 0.6 m/s, pause across the release at 0.6 s, push again, rest to equilibrium (0.73 s).
  // Advance 0.336 m.
  return {{0.0, 0.6},  {0.30, 0.6}, {0.32, 0.0}, {0.70, 0.0},
          {0.72, 0.6}, {0.95, 0.6}, {0.97, 0.0}, {1.70, 0.0}};
}

SpecParse parse_job_spec(const nlohmann::json& body, const CalibrationResolver& resolver) {
  SpecParse r;
  auto& e = r.errors;
  JobSpec& s = r.spec;
  if (!body.is_object()) {
    e.push_back({"", "the job spec must be a JSON object"});
    return r;
  }
  Reader top(body, "", e);
  top.reject_unknown({"scope", "beta_deg", "material", "mesh", "colon", "motion", "release_time_s",
                      "end_time_s", "contact", "numerics", "output"});
  if (body.contains("scope"))
    parse_scope(body.at("scope"), s.scope, e);
  else
    top.error("scope", "is required");
  top.number("beta_deg", 0.0, 60.0, kDeg, s.beta_rad, true);
  if (body.contains("material"))
    parse_material(body.at("material"), s.material, e, resolver);
  else
    top.error("material", "is required");

  s.mesh.preset = "default";
  s.mesh.element_size_m = *mesh_preset_size_m("default");
  if (body.contains("mesh")) {
    const json& m = body.at("mesh");
    if (m.is_string()) {
      if (auto h = mesh_preset_size_m(m.get<std::string>())) {
        s.mesh.preset = m.get<std::string>();
        s.mesh.element_size_m = *h;
      } else {
        e.push_back({"/mesh",
                     "unknown mesh preset; use coarse, default, fine or {\"element_size_mm\": h}"});
      }
    } else if (m.is_object()) {
      Reader mr(m, "/mesh", e);
      mr.reject_unknown({"element_size_mm"});
      s.mesh.preset = "custom";
      mr.number("element_size_mm", 1.0, 20.0, kMm, s.mesh.element_size_m, true);
    } else {
      e.push_back({"/mesh", "must be a preset name or an object"});
    }
  }

  if (body.contains("colon")) {
    const json& c = body.at("colon");
    if (!c.is_object()) {
      e.push_back({"/colon", "must be an object"});
    } else {
      Reader cr(c, "/colon", e);
      cr.reject_unknown(
          {"inner_diameter_mm", "wall_thickness_mm", "apex_radius_mm", "ascending_end"});
      cr.number("inner_diameter_mm", 20.0, 100.0, kMm, s.colon.inner_diameter_m);
      cr.number("wall_thickness_mm", 0.5, 10.0, kMm, s.colon.wall_thickness_m);
      cr.number("apex_radius_mm", 10.0, 200.0, kMm, s.colon.apex_radius_m);
      if (c.contains("ascending_end")) {
        const json& end = c.at("ascending_end");
        if (end.is_string() && (end == "open" || end == "closed"))
          s.colon.ascending_end = end.get<std::string>();
        else
          cr.error("ascending_end", "must be \"open\" or \"closed\"");
      }
    }
  }
  // The scope must fit in the lumen (each field's own range is checked above).
  if (s.scope.diameter_m >= s.colon.inner_diameter_m) {
    const bool custom = body.contains("scope") && body.at("scope").is_object();
    char msg[128];
    std::snprintf(msg, sizeof msg,
                  "the scope (%g mm) must be thinner than the colon's inner diameter (%g mm)",
                  s.scope.diameter_m / kMm, s.colon.inner_diameter_m / kMm);
    e.push_back({custom ? "/scope/diameter_mm" : "/scope", msg});
  }
  // The colon must be buildable at this β: the solver's own checks (build_centerline), so that
  // an impossible geometry is refused here and not after the job waited in the queue.
  const bool geometry_read = std::none_of(e.begin(), e.end(), [](const FieldError& f) {
    return f.pointer.rfind("/beta_deg", 0) == 0 || f.pointer.rfind("/colon", 0) == 0;
  });
  if (geometry_read) {
    if (auto cl = geometry::build_centerline(s.colon, s.beta_rad); !cl) {
      const std::string& why = cl.error().message;
      const bool apex = why.find("apex") != std::string::npos;
      char msg[256];
      std::snprintf(msg, sizeof msg,
                    "%s (inner diameter %g mm, wall %g mm, apex %g mm, beta %g deg)", why.c_str(),
                    s.colon.inner_diameter_m / kMm, s.colon.wall_thickness_m / kMm,
                    s.colon.apex_radius_m / kMm, s.beta_rad * 180.0 / std::numbers::pi);
      e.push_back({apex ? "/colon/apex_radius_mm" : "/colon/inner_diameter_mm", msg});
    }
  }

  if (body.contains("motion")) {
    const json& m = body.at("motion");
    if (!m.is_array() || m.empty() || m.size() > 1000) {
      e.push_back({"/motion", "must be an array of 1 to 1000 {t_s, velocity_mm_s} points"});
    } else {
      double last_t = -1.0;
      for (size_t i = 0; i < m.size(); ++i) {
        const std::string base = "/motion/" + std::to_string(i);
        if (!m[i].is_object()) {
          e.push_back({base, "must be an object {t_s, velocity_mm_s}"});
          continue;
        }
        Reader pr(m[i], base, e);
        pr.reject_unknown({"t_s", "velocity_mm_s"});
        MotionPoint p;
        const bool has_t = pr.number("t_s", 0.0, 100.0, 1.0, p.t_s, true);
        pr.number("velocity_mm_s", -5000.0, 5000.0, kMm, p.velocity_m_s, true);
        if (has_t && p.t_s <= last_t) pr.error("t_s", "times must increase strictly");
        if (has_t) last_t = p.t_s;
        s.motion.push_back(p);
      }
    }
  } else {
    s.motion = default_motion();
  }

  top.number("release_time_s", 0.0, 100.0, 1.0, s.release_time_s);
  top.number("end_time_s", 1e-4, 100.0, 1.0, s.end_time_s);

  if (body.contains("contact")) {
    const json& c = body.at("contact");
    if (!c.is_object()) {
      e.push_back({"/contact", "must be an object"});
    } else {
      Reader cr(c, "/contact", e);
      cr.reject_unknown({"friction", "friction_law"});
      cr.number("friction", 0.0, 2.0, 1.0, s.contact.friction);
      if (c.contains("friction_law")) {
        const json& law = c.at("friction_law");
        if (law.is_string() && (law == "regularized" || law == "stick"))
          s.contact.friction_law = law.get<std::string>();
        else
          cr.error("friction_law", "must be \"regularized\" or \"stick\"");
      }
    }
  }
  if (body.contains("numerics")) {
    const json& c = body.at("numerics");
    if (!c.is_object()) {
      e.push_back({"/numerics", "must be an object"});
    } else {
      NumericsSpec& n = s.numerics;
      Reader nr(c, "/numerics", e);
      nr.reject_unknown({"rod_segment_mm", "tip_inside_mm", "entry_tilt_deg",
                         "contact_stiffness_scale", "contact_hardening_fraction",
                         "contact_damping_ratio", "contact_skin_mm", "colon_damping_per_s",
                         "scope_damping_per_s", "scope_relative_damping_per_s", "bending_scale",
                         "dt_safety", "mass_scaling_dt_s", "max_added_mass_fraction"});
      if (nr.number("rod_segment_mm", 0.0, 20.0, kMm, n.rod_segment_m) && n.rod_segment_m > 0.0 &&
          n.rod_segment_m < 1.0 * kMm)
        nr.error("rod_segment_mm", "must be 0 (automatic) or between 1 and 20");
      nr.number("tip_inside_mm", 0.0, 100.0, kMm, n.tip_inside_m);
      nr.number("entry_tilt_deg", -20.0, 20.0, kDeg, n.entry_tilt_rad);
      nr.number("contact_stiffness_scale", 0.1, 1e4, 1.0, n.contact_stiffness_scale);
      if (nr.number("contact_hardening_fraction", 0.0, 1.0, 1.0, n.contact_hardening_fraction) &&
          n.contact_hardening_fraction > 0.0 && n.contact_hardening_fraction < 0.01)
        nr.error("contact_hardening_fraction", "must be 0 (linear penalty) or between 0.01 and 1");
      nr.number("contact_damping_ratio", 0.0, 1.0, 1.0, n.contact_damping_ratio);
      nr.number("contact_skin_mm", 0.5, 20.0, kMm, n.contact_margin_m);
      nr.number("colon_damping_per_s", 0.0, 1e4, 1.0, n.colon_damping_per_s);
      nr.number("scope_damping_per_s", 0.0, 1e4, 1.0, n.scope_damping_per_s);
      nr.number("scope_relative_damping_per_s", 0.0, 1e4, 1.0, n.scope_relative_damping_per_s);
      nr.number("bending_scale", 0.01, 100.0, 1.0, n.bending_scale);
      nr.number("dt_safety", kMinDtSafety, 1.0, 1.0, n.dt_safety);
      // 1e-3 s used to be allowed: it added 57 kg to a 0.15 kg colon. The API's defaults are
      // 2e-5 s (coarse), 1.25e-5 s (default) and 7.5e-6 s (fine); 1e-4 s is 5 x the coarsest.
      if (c.contains("mass_scaling_dt_s") && c.at("mass_scaling_dt_s").is_number() &&
          c.at("mass_scaling_dt_s").get<double>() > kMaxMassScalingDtS) {
        char msg[240];
        std::snprintf(msg, sizeof msg,
                      "must be between 0.0 and %g s (the defaults are 2e-05 s coarse, 1.25e-05 s "
                      "default, 7.5e-06 s fine; a larger floor adds mass to the colon)",
                      kMaxMassScalingDtS);
        nr.error("mass_scaling_dt_s", msg);
      } else {
        nr.number("mass_scaling_dt_s", 0.0, kMaxMassScalingDtS, 1.0, n.mass_scaling_dt_s);
      }
      // 1, the solver's guard (NumericsSpec::max_added_mass_fraction): more mass scaling than
      // the body's own mass has to be asked for.
      if (c.contains("max_added_mass_fraction")) {
        const json& f = c.at("max_added_mass_fraction");
        if (!f.is_number() || !std::isfinite(f.get<double>()) || f.get<double>() <= 0.0 ||
            f.get<double>() > kMaxAddedMassFraction) {
          char msg[200];
          std::snprintf(msg, sizeof msg,
                        "must be a number in (0.0, %.1f]: the added mass allowed per body, as a "
                        "fraction of its own mass (1; 1.0 = its own mass)",
                        kMaxAddedMassFraction);
          nr.error("max_added_mass_fraction", msg);
        } else {
          n.max_added_mass_fraction = f.get<double>();
        }
      }
    }
  }
  // Mass-scaling floor proportional to the element size unless given: 2e-5 s at 8 mm (coarse),
  // 1.25e-5 s at 5 mm (default). The penalty frequency on a wall node grows as 1/sqrt(h) and
  // the shell's bending frequency as 1/h, so a fixed floor adds ever more mass on finer meshes
  // (docs/reproduction.md, "Mesh").
  if (!(body.contains("numerics") && body.at("numerics").is_object() &&
        body.at("numerics").contains("mass_scaling_dt_s")))
    s.numerics.mass_scaling_dt_s = kMassScalingDtPerM * s.mesh.element_size_m;
  if (body.contains("output")) {
    const json& o = body.at("output");
    if (!o.is_object()) {
      e.push_back({"/output", "must be an object"});
    } else {
      Reader orr(o, "/output", e);
      orr.reject_unknown({"sample_interval_s", "frame_interval_s", "vtk"});
      orr.number("sample_interval_s", 1e-5, 10.0, 1.0, s.output.sample_interval_s);
      orr.number("frame_interval_s", 1e-4, 10.0, 1.0, s.output.frame_interval_s);
      if (o.contains("vtk")) {
        if (o.at("vtk").is_boolean())
          s.output.vtk = o.at("vtk").get<bool>();
        else
          orr.error("vtk", "must be true or false");
      }
      // Every frame stores the whole mesh and every sample a series row: bound what one job
      // writes into the database (fine mesh: ~0.1 MB a frame).
      auto bound = [&](const char* key, double interval, double most) {
        const double n = s.end_time_s / interval;
        if (n <= most) return;
        char msg[160];
        std::snprintf(msg, sizeof msg,
                      "would store %.0f entries over end_time_s %g s; at most %.0f (an interval "
                      "of at least %g s)",
                      n, s.end_time_s, most, s.end_time_s / most);
        orr.error(key, msg);
      };
      bound("frame_interval_s", s.output.frame_interval_s, kMaxFrames);
      bound("sample_interval_s", s.output.sample_interval_s, kMaxSamples);
    }
  }
  return r;
}

namespace {
/// SAX pass of parse_json_body: the first key given twice in one object, and its JSON pointer.
/// A parse error ends it (the DOM parse that follows reports it).
class DuplicateKeys final : public nlohmann::json_sax<json> {
 public:
  std::string duplicate;
  std::string pointer;  ///< of the second occurrence, e.g. "/colon/inner_diameter_mm"
  bool null() override { return value(); }
  bool boolean(bool /*val*/) override { return value(); }
  bool number_integer(number_integer_t /*val*/) override { return value(); }
  bool number_unsigned(number_unsigned_t /*val*/) override { return value(); }
  bool number_float(number_float_t /*val*/, const string_t& /*s*/) override { return value(); }
  bool string(string_t& /*val*/) override { return value(); }
  bool binary(binary_t& /*val*/) override { return value(); }
  bool start_object(std::size_t /*elements*/) override {
    value();
    frames_.push_back({false, 0, {}, {}});
    return true;
  }
  bool key(string_t& val) override {
    if (frames_.empty()) return true;
    Frame& f = frames_.back();
    f.key = val;
    if (duplicate.empty() && !f.keys.insert(val).second) {
      duplicate = val;
      pointer = path();
    }
    return true;
  }
  bool end_object() override {
    if (!frames_.empty()) frames_.pop_back();
    return true;
  }
  bool start_array(std::size_t /*elements*/) override {
    value();
    frames_.push_back({true, 0, {}, {}});
    return true;
  }
  bool end_array() override {
    if (!frames_.empty()) frames_.pop_back();
    return true;
  }
  bool parse_error(std::size_t /*position*/, const std::string& /*last_token*/,
                   const nlohmann::detail::exception& /*ex*/) override {
    return false;
  }

 private:
  struct Frame {
    bool array = false;
    std::size_t next = 0;        ///< array: index of the next element
    std::string key;             ///< object: the current member's key (array: its index)
    std::set<std::string> keys;  ///< object: the keys seen
  };
  /// A value starts: in an array it is the next element.
  bool value() {
    if (!frames_.empty() && frames_.back().array)
      frames_.back().key = std::to_string(frames_.back().next++);
    return true;
  }
  [[nodiscard]] std::string path() const {
    std::string p;
    for (const auto& f : frames_) {
      p += '/';
      p += Reader::escape(f.key);
    }
    return p;
  }
  std::vector<Frame> frames_;  // per open object or array
};
}  // namespace

std::optional<nlohmann::json> parse_json_body(std::string_view text, std::string& error,
                                              int max_depth) {
  std::string pointer;
  return parse_json_body(text, error, pointer, max_depth);
}

std::optional<nlohmann::json> parse_json_body(std::string_view text, std::string& error,
                                              std::string& error_pointer, int max_depth) {
  error_pointer.clear();
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    error = "the request body is empty; send a JSON object";
    return std::nullopt;
  }
  // nlohmann::json takes a NUL byte outside a string for the end of the input and ignores what
  // follows; JSON text has no NUL outside a string and none unescaped inside one (RFC 8259 §7).
  if (const auto nul = text.find('\0'); nul != std::string_view::npos) {
    error = "a NUL byte at byte " + std::to_string(nul) +
            " (JSON text cannot contain one; inside a string write \\u0000)";
    return std::nullopt;
  }
  int depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      if (++depth > max_depth) {
        error = "JSON nested deeper than " + std::to_string(max_depth) + " levels at byte " +
                std::to_string(i);
        return std::nullopt;
      }
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  // A key given twice would silently take its last value (RFC 8259 leaves it undefined). Found
  // in a SAX pass: nlohmann's callback parser rescans the enclosing array at each object's end,
  // so 200 000 `{}` in an 800 kB body took 8 s of a request thread.
  DuplicateKeys keys;
  if (json::sax_parse(text.begin(), text.end(), &keys) && !keys.duplicate.empty()) {
    error =
        "the key \"" + keys.duplicate + "\" appears twice in one object (at " + keys.pointer + ")";
    error_pointer = keys.pointer;
    return std::nullopt;
  }
  try {
    return json::parse(text.begin(), text.end());  // a malformed body throws here
  } catch (const json::parse_error& e) {
    error = "malformed JSON at byte " + std::to_string(e.byte);
  } catch (const json::out_of_range& e) {
    error = "a number in the JSON is out of range";
  } catch (const std::exception& e) {
    error = "malformed JSON";
  }
  return std::nullopt;
}

std::string json_digest(const nlohmann::json& value) {
  const std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {
/// Rounds a unit-converted value to 12 significant digits, so that 30° -> rad -> ° reads 30.
double clean(double v) {
  if (v == 0.0 || !std::isfinite(v)) return v;
  const double scale = std::pow(10.0, 11 - std::floor(std::log10(std::fabs(v))));
  return std::round(v * scale) / scale;
}
}  // namespace

nlohmann::json material_to_json(const MaterialSpec& m) {
  if (m.model != "mooney-rivlin-3") {
    json j = {{"model", m.model}, {"density_kg_m3", m.density_kg_m3}};
    const auto params = calibration::base_parameters(m.model);
    for (std::size_t i = 0; i < params.size() && i < m.base_params.size(); ++i) {
      if (params[i].first == "fibre_angle_rad")
        j["fibre_angle_deg"] = m.base_params[i] / kDeg;
      else
        j[params[i].first] = m.base_params[i];
    }
    return j;
  }
  json j = {{"model", m.model},
            {"c10_pa", m.c10_pa},
            {"c01_pa", m.c01_pa},
            {"c11_pa", m.c11_pa},
            {"density_kg_m3", m.density_kg_m3}};
  if (m.effects.empty()) return j;
  // One effect as "effect" (the form every client reads); a chain as the list "effects".
  if (m.effects.size() == 1)
    j["effect"] = m.effects[0];
  else
    j["effects"] = m.effects;
  auto has = [&](const char* e) {
    return std::find(m.effects.begin(), m.effects.end(), e) != m.effects.end();
  };
  if (has("viscoelastic")) {
    j["prony_g"] = m.prony_g;
    j["prony_tau_s"] = m.prony_tau_s;
  }
  if (has("strain_stiffening") || has("anisotropy")) {
    j["k1_pa"] = m.k1_pa;
    j["k2"] = m.k2;
    if (has("strain_stiffening")) j["jm"] = m.jm;
    if (has("anisotropy")) j["fibre_axis"] = m.fibre_axis;
  }
  if (has("mullins")) {
    j["mullins_r"] = m.mullins_r;
    j["mullins_m_pa"] = m.mullins_m_pa;
  }
  return j;
}

nlohmann::json spec_to_json(const JobSpec& s) {
  json motion = json::array();
  for (const auto& p : s.motion)
    motion.push_back({{"t_s", p.t_s}, {"velocity_mm_s", clean(p.velocity_m_s / kMm)}});
  json scope = {{"diameter_mm", clean(s.scope.diameter_m / kMm)},
                {"length_mm", clean(s.scope.length_m / kMm)},
                {"youngs_modulus_pa", s.scope.youngs_modulus_pa},
                {"poisson_ratio", s.scope.poisson_ratio},
                {"density_kg_m3", s.scope.density_kg_m3}};
  // Round-trips through parse_job_spec: presets by name, anything else as an explicit object.
  const json material = material_to_json(s.material);
  json mesh = {{"element_size_mm", clean(s.mesh.element_size_m / kMm)}};
  return {{"scope", s.scope.name == "custom" ? json(scope) : json(s.scope.name)},
          {"beta_deg", clean(s.beta_rad / kDeg)},
          {"material", s.material.name == "custom" ? json(material) : json(s.material.name)},
          {"mesh", s.mesh.preset == "custom" ? json(mesh) : json(s.mesh.preset)},
          {"colon",
           {{"inner_diameter_mm", clean(s.colon.inner_diameter_m / kMm)},
            {"wall_thickness_mm", clean(s.colon.wall_thickness_m / kMm)},
            {"apex_radius_mm", clean(s.colon.apex_radius_m / kMm)},
            {"ascending_end", s.colon.ascending_end}}},
          {"motion", motion},
          {"release_time_s", s.release_time_s},
          {"end_time_s", s.end_time_s},
          {"contact", {{"friction", s.contact.friction}, {"friction_law", s.contact.friction_law}}},
          {"numerics",
           {{"rod_segment_mm", clean(s.numerics.rod_segment_m / kMm)},
            {"tip_inside_mm", clean(s.numerics.tip_inside_m / kMm)},
            {"entry_tilt_deg", clean(s.numerics.entry_tilt_rad / kDeg)},
            {"contact_stiffness_scale", s.numerics.contact_stiffness_scale},
            {"contact_hardening_fraction", s.numerics.contact_hardening_fraction},
            {"contact_damping_ratio", s.numerics.contact_damping_ratio},
            {"contact_skin_mm", clean(s.numerics.contact_margin_m / kMm)},
            {"colon_damping_per_s", s.numerics.colon_damping_per_s},
            {"scope_damping_per_s", s.numerics.scope_damping_per_s},
            {"scope_relative_damping_per_s", s.numerics.scope_relative_damping_per_s},
            {"bending_scale", s.numerics.bending_scale},
            {"dt_safety", s.numerics.dt_safety},
            {"mass_scaling_dt_s", s.numerics.mass_scaling_dt_s},
            {"max_added_mass_fraction", s.numerics.max_added_mass_fraction}}},
          {"output",
           {{"sample_interval_s", s.output.sample_interval_s},
            {"frame_interval_s", s.output.frame_interval_s},
            {"vtk", s.output.vtk}}}};
}

json resolved_spec_to_json(const JobSpec& s) {
  json j = spec_to_json(s);
  j["material"] = material_to_json(s.material);
  j["scope"] = {{"diameter_mm", clean(s.scope.diameter_m / kMm)},
                {"length_mm", clean(s.scope.length_m / kMm)},
                {"youngs_modulus_pa", s.scope.youngs_modulus_pa},
                {"poisson_ratio", s.scope.poisson_ratio},
                {"density_kg_m3", s.scope.density_kg_m3}};
  return j;
}

std::vector<FieldError> spec_warnings(const JobSpec& s) {
  std::vector<FieldError> w;
  char msg[400];
  const double e0 = calibration::small_strain_modulus_pa(s.material);
  if (s.material.model == "mooney-rivlin-3" && e0 < kKpaWarningModulusPa) {
    std::snprintf(msg, sizeof msg,
                  "the small-strain modulus 6(c10_pa + c01_pa) = %.4g Pa is below %g Pa: the "
                  "constants look like kPa typed as Pa (he2019 is c10_pa 652.01, c01_pa 42800, "
                  "c11_pa 219100, 6(C10+C01) = 260.7 kPa); the job runs as given",
                  e0, kKpaWarningModulusPa);
    w.push_back({s.material.name == "custom" ? "/material/c10_pa" : "/material", msg});
  }
  const double advance_m = scenario::motion_advance(s.motion, s.end_time_s);
  if (advance_m < kMinAdvanceWarningM) {
    std::snprintf(msg, sizeof msg,
                  "the motion advances the scope by %.3g mm in all (the integral of "
                  "velocity_mm_s up to end_time_s %g s), under %g mm: velocity_mm_s is in mm/s "
                  "(the default push is 600 mm/s); the job runs as given",
                  advance_m / kMm, s.end_time_s, kMinAdvanceWarningM / kMm);
    w.push_back({"/motion", msg});
  }
  return w;
}

}  // namespace colonsim::jobs
