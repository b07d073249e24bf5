#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "colonsim/geometry.hpp"

namespace colonsim::geometry {

Centerline::Centerline(std::vector<CurvePiece> pieces) : pieces_(std::move(pieces)) {
  s0_.reserve(pieces_.size());
  for (const auto& p : pieces_) {
    s0_.push_back(total_);
    total_ += p.length;
  }
}

size_t Centerline::piece_index(double s) const {
  size_t i = 0;
  while (i + 1 < pieces_.size() && s >= s0_[i + 1]) ++i;
  return i;
}

Eigen::Vector3d Centerline::point(double s) const {
  s = std::clamp(s, 0.0, total_);
  const size_t i = piece_index(s);
  const CurvePiece& p = pieces_[i];
  const double ds = s - s0_[i];
  const double th0 = p.heading0;
  Eigen::Vector2d q;
  if (std::abs(p.curvature) < 1e-12) {
    q = p.start + ds * Eigen::Vector2d(std::cos(th0), std::sin(th0));
  } else {
    const double k = p.curvature;
    const double th = th0 + k * ds;
    q = p.start +
        Eigen::Vector2d((std::sin(th) - std::sin(th0)) / k, -(std::cos(th) - std::cos(th0)) / k);
  }
  return {q.x(), q.y(), 0.0};
}

Eigen::Vector3d Centerline::tangent(double s) const {
  s = std::clamp(s, 0.0, total_);
  const size_t i = piece_index(s);
  const CurvePiece& p = pieces_[i];
  const double th = p.heading0 + p.curvature * (s - s0_[i]);
  return {std::cos(th), std::sin(th), 0.0};
}

const std::string& Centerline::region(double s) const {
  return pieces_[piece_index(s)].region;
}

double Centerline::closest_s(const Eigen::Vector3d& p) const {
  const Eigen::Vector2d q(p.x(), p.y());
  double best_s = 0.0, best_d2 = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < pieces_.size(); ++i) {
    const CurvePiece& c = pieces_[i];
    const Eigen::Vector2d t0(std::cos(c.heading0), std::sin(c.heading0));
    double ds = 0.0;
    if (std::abs(c.curvature) < 1e-12) {
      ds = (q - c.start).dot(t0);
    } else {
      // Centre c.start + n0/k, n0 the left normal; the heading at q's polar angle psi about it is
      // psi + pi/2 (k > 0) or psi - pi/2 (k < 0). The turn from heading0 is wrapped about the
      // piece's mid-turn, so an arc turning less than 2 pi maps q to one ds.
      const double k = c.curvature;
      const Eigen::Vector2d ctr = c.start + Eigen::Vector2d(-t0.y(), t0.x()) / k;
      const Eigen::Vector2d r = q - ctr;
      const double th = std::atan2(r.y(), r.x()) + (k > 0.0 ? 0.5 : -0.5) * std::numbers::pi;
      const double mid = 0.5 * k * c.length;
      const double turn = std::remainder(th - c.heading0 - mid, 2.0 * std::numbers::pi) + mid;
      ds = turn / k;
    }
    const double s = s0_[i] + std::clamp(ds, 0.0, c.length);
    const double d2 = (point(s).head<2>() - q).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best_s = s;
    }
  }
  return best_s;
}

bool Centerline::beyond_ends(const Eigen::Vector3d& p) const {
  if (pieces_.empty()) return false;
  const Eigen::Vector3d q(p.x(), p.y(), 0.0);
  const double s = closest_s(q);
  if (s <= 0.0) {
    const bool past_plane = (q - point(0.0)).dot(tangent(0.0)) < 0.0;
    if (!start_closed()) return past_plane;
    return past_plane && (p - point(0.0)).norm() > start_cap_radius_;
  }
  if (s >= total_) return (q - point(total_)).dot(tangent(total_)) > 0.0;
  return false;
}

std::string Centerline::region_of(const Eigen::Vector3d& p) const {
  return beyond_ends(p) ? std::string("outside") : region(closest_s(p));
}

double centerline_length(const ColonSpec& c, double beta) {
  const double half = 0.5 * c.flexure_span_m;
  double len = c.ascending_length_m + c.flexure_radius_m * (0.5 * std::numbers::pi + beta);
  if (beta > 0.0) {
    len += 2.0 * half / std::cos(beta) - 2.0 * c.apex_radius_m * std::tan(beta) +
           2.0 * beta * c.apex_radius_m;
  } else {
    len += 2.0 * half;
  }
  return len;
}

Result<Centerline> build_centerline(const ColonSpec& c, double beta) {
  constexpr double kPi = std::numbers::pi;
  if (c.ascending_end != "open" && c.ascending_end != "closed") {
    return Error{"invalid_model", "ascending_end must be \"open\" or \"closed\""};
  }
  if (!(beta >= 0.0 && beta <= kPi / 3.0 + 1e-12)) {
    return Error{"invalid_model", "beta must lie in [0, 60] degrees"};
  }
  const double r_mid = 0.5 * (c.inner_diameter_m + c.wall_thickness_m);
  if (c.flexure_radius_m <= r_mid) {
    return Error{"invalid_model", "hepatic flexure radius must exceed the tube mid-surface radius"};
  }
  std::vector<CurvePiece> pieces;
  CurvePiece asc{"ascending", {0.0, 0.0}, 0.5 * kPi, c.ascending_length_m, 0.0};
  pieces.push_back(asc);
  const Eigen::Vector2d p1(0.0, c.ascending_length_m);
  const double R = c.flexure_radius_m;
  CurvePiece hep{"hepatic_flexure", p1, 0.5 * kPi, R * (0.5 * kPi + beta), -1.0 / R};
  pieces.push_back(hep);
  Centerline tmp(pieces);
  const Eigen::Vector3d e = tmp.point(tmp.length());
  const Eigen::Vector2d hep_end(e.x(), e.y());
  const double half = 0.5 * c.flexure_span_m;
  const double cap = c.ascending_end == "closed" ? r_mid : 0.0;
  if (beta <= 0.0) {
    pieces.push_back({"transverse", hep_end, 0.0, 2.0 * half, 0.0});
    Centerline out(std::move(pieces));
    out.close_start(cap);
    return out;
  }
  const double leg = half / std::cos(beta);
  const double Ra = c.apex_radius_m;
  const double trim = Ra * std::tan(beta);
  if (trim >= leg) {
    return Error{"invalid_model", "apex radius too large for the transverse legs at this beta"};
  }
  if (Ra <= r_mid) {
    return Error{"invalid_model", "apex radius must exceed the tube mid-surface radius"};
  }
  const Eigen::Vector2d d1(std::cos(beta), -std::sin(beta));
  pieces.push_back({"transverse", hep_end, -beta, leg - trim, 0.0});
  const Eigen::Vector2d a0 = hep_end + (leg - trim) * d1;
  pieces.push_back({"transverse", a0, -beta, 2.0 * beta * Ra, 1.0 / Ra});
  Centerline tmp2(pieces);
  const Eigen::Vector3d a1 = tmp2.point(tmp2.length());
  pieces.push_back({"transverse", {a1.x(), a1.y()}, beta, leg - trim, 0.0});
  Centerline out(std::move(pieces));
  out.close_start(cap);
  return out;
}

}  // namespace colonsim::geometry
