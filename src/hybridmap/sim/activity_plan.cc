#include "hybridmap/sim/activity_plan.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace hybridmap::sim {
namespace {

double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// The angle from `a` to `b`, in [-pi, pi].
double AngleTo(double a, double b) { return std::remainder(b - a, 2 * M_PI); }

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// Seconds to turn by `angle` (rad) and step `step_m` (m) while blending walking and standing.
double TurnSeconds(double angle, double step_m = 0.0) {
  return 0.5 + 0.5 * std::abs(angle) / M_PI + step_m / 0.8;
}

// How far in front of a seat's stance the walk there ends (and the walk away begins).
constexpr double kStepBack_m = 0.5;

// Seconds to blend standing into the activity (and back).
double BlendSeconds(ActivityKind kind) {
  switch (kind) {
    case ActivityKind::kStand:
      return 0.3;
    case ActivityKind::kSit:
      return 1.1;
    case ActivityKind::kBend:
      return 0.9;
    case ActivityKind::kCrouch:
      return 1.0;
    case ActivityKind::kGesture:
      return 0.9;
  }
  return 0.5;
}

// Distance from `p` to the footprint `f` (0 inside).
double DistanceTo(const Footprint& f, const Eigen::Vector2d& p) {
  const double dx = std::max({f.min.x() - p.x(), 0.0, p.x() - f.max.x()});
  const double dy = std::max({f.min.y() - p.y(), 0.0, p.y() - f.max.y()});
  return std::hypot(dx, dy);
}

}  // namespace

StatusOr<std::vector<ActivityKind>> ParseActivities(const std::string& text) {
  std::vector<ActivityKind> kinds;
  auto add = [&](ActivityKind k) {
    if (std::find(kinds.begin(), kinds.end(), k) == kinds.end()) kinds.push_back(k);
  };
  std::stringstream in(text);
  std::string word;
  int words = 0;
  while (std::getline(in, word, ',')) {
    word.erase(0, word.find_first_not_of(" \t"));
    word.erase(word.find_last_not_of(" \t") + 1);
    ++words;
    if (word == "walk") continue;
    if (word == "mixed") {
      for (ActivityKind k : {ActivityKind::kStand, ActivityKind::kSit, ActivityKind::kBend,
                             ActivityKind::kCrouch, ActivityKind::kGesture})
        add(k);
    } else if (word == "stand") {
      add(ActivityKind::kStand);
    } else if (word == "sit") {
      add(ActivityKind::kSit);
    } else if (word == "bend") {
      add(ActivityKind::kBend);
    } else if (word == "crouch") {
      add(ActivityKind::kCrouch);
    } else if (word == "gesture") {
      add(ActivityKind::kGesture);
    } else {
      return InvalidArgumentError("sim option 'activities' is '" + text + "': unknown '" + word +
                                  "' (expected walk, mixed or a list of walk, stand, sit, bend, "
                                  "crouch, gesture)");
    }
  }
  if (words == 0) {
    return InvalidArgumentError(
        "sim option 'activities' is empty (expected walk, mixed or a list of walk, stand, sit, "
        "bend, crouch, gesture)");
  }
  return kinds;
}

const char* ActivityLabel(ActivityKind kind) {
  switch (kind) {
    case ActivityKind::kSit:
      return "sitting";
    case ActivityKind::kBend:
      return "bending";
    case ActivityKind::kCrouch:
      return "crouching";
    case ActivityKind::kStand:
    case ActivityKind::kGesture:
      return "standing";
  }
  return "standing";
}

FloorPath::FloorPath(std::vector<Eigen::Vector2d> p) : points(std::move(p)) {
  s.clear();
  for (size_t i = 0; i < points.size(); ++i) {
    s.push_back(i == 0 ? 0.0 : s.back() + (points[i] - points[i - 1]).norm());
  }
}

Eigen::Vector2d FloorPath::At(double d) const {
  if (points.empty()) return Eigen::Vector2d::Zero();
  if (points.size() == 1) return points[0];
  d = std::clamp(d, 0.0, s.back());
  size_t k = 1;
  while (k + 1 < s.size() && s[k] < d) ++k;
  const double f = (d - s[k - 1]) / std::max(s[k] - s[k - 1], 1e-9);
  return points[k - 1] + f * (points[k] - points[k - 1]);
}

double FloorPath::Yaw(double d) const {
  const Eigen::Vector2d ahead = At(d + 0.35) - At(d - 0.35);
  return ahead.norm() > 1e-6 ? std::atan2(ahead.y(), ahead.x()) : 0.0;
}

FloorPath FloorPath::Prefix(double d) const {
  std::vector<Eigen::Vector2d> p;
  for (size_t i = 0; i < points.size() && s[i] < d; ++i) p.push_back(points[i]);
  const Eigen::Vector2d end = At(d);
  if (p.empty() || (p.back() - end).norm() > 1e-9) p.push_back(end);
  return FloorPath(std::move(p));
}

double ActivityPlan::end_s() const { return legs_.empty() ? 0.0 : legs_.back().t1; }

ActivityPlan::Sample ActivityPlan::At(double t) const {
  Sample out;
  if (legs_.empty()) return out;
  t = std::clamp(t, legs_.front().t0, legs_.back().t1);
  size_t i = 0;
  while (i + 1 < legs_.size() && legs_[i].t1 <= t) ++i;
  const Leg& leg = legs_[i];
  if (leg.action < 0) {
    const double d = speed_mps_ * (t - leg.t0);
    out.position = leg.path.At(d);
    out.yaw_rad = leg.path.Yaw(d);
    out.clip_time_s = leg.clip_s + (t - leg.t0);
    out.pose.walk_weight = 1.0;
    out.label = "walking";
    return out;
  }
  const PlannedAction& a = actions_[static_cast<size_t>(leg.action)];
  out.position = a.position;
  out.clip_time_s = leg.clip_s;
  out.pose = a.pose;
  out.pose.time_s = t - a.t0;
  out.yaw_rad = a.yaw_hold;
  auto share = [t](double from, double to) {
    return to > from ? std::clamp((t - from) / (to - from), 0.0, 1.0) : 1.0;
  };
  const char* activity = ActivityLabel(a.pose.kind);
  if (t < a.t_stand) {
    const double s = SmoothStep(share(a.t0, a.t_stand));
    out.pose.walk_weight = 1.0 - s;
    out.pose.weight = 0.0;
    out.yaw_rad = a.yaw_in + s * AngleTo(a.yaw_in, a.yaw_hold);
    out.position = a.step_from + s * (a.position - a.step_from);
    out.label = s < 0.5 ? "walking" : "standing";
  } else if (t < a.t_release) {
    out.pose.walk_weight = 0.0;
    out.pose.weight = share(a.t_stand, a.t_active);
    out.label = out.pose.weight < 0.5 ? "standing" : activity;
  } else if (t < a.t_standing) {
    out.pose.walk_weight = 0.0;
    out.pose.weight = 1.0 - share(a.t_release, a.t_standing);
    out.label = out.pose.weight < 0.5 ? "standing" : activity;
  } else {
    const double s = SmoothStep(share(a.t_standing, a.t1));
    out.pose.walk_weight = s;
    out.pose.weight = 0.0;
    out.yaw_rad = a.yaw_hold + s * AngleTo(a.yaw_hold, a.yaw_out);
    out.position = a.position + s * (a.step_from - a.position);
    out.label = s < 0.5 ? "standing" : "walking";
  }
  return out;
}

std::vector<SeatSlot> FindSeatSlots(const Room& room) {
  std::vector<SeatSlot> slots;
  int resource = 0;
  for (size_t i = 0; i < room.furniture.size(); ++i) {
    const Footprint& f = room.furniture[i];
    if (f.seat_height_m <= 0.0) continue;
    const Eigen::Vector2d size = f.max - f.min;
    if (f.seat_front.norm() > 0.5) {  // a sofa
      const Eigen::Vector2d front = f.seat_front.normalized();
      const bool along_y = std::abs(front.x()) > 0.5;
      const double lo = along_y ? f.min.y() : f.min.x(), hi = along_y ? f.max.y() : f.max.x();
      const double edge = along_y ? (front.x() > 0 ? f.max.x() : f.min.x())
                                  : (front.y() > 0 ? f.max.y() : f.min.y());
      const double inner = hi - lo - 2 * kSofaArm_m;
      const int n = std::max(1, static_cast<int>(std::floor(inner / 0.6)));
      for (int j = 0; j < n; ++j) {
        const double c = lo + kSofaArm_m + (j + 0.5) * inner / n;
        SeatSlot s;
        s.furniture = static_cast<int>(i);
        s.resource = resource++;
        s.edge = along_y ? Eigen::Vector2d(edge, c) : Eigen::Vector2d(c, edge);
        s.front = front;
        s.height_m = f.seat_height_m;
        s.depth_m = (along_y ? size.x() : size.y()) - kSofaBack_m;
        slots.push_back(s);
      }
    } else {  // a box: any side, one person at a time
      const Eigen::Vector2d centre = 0.5 * (f.min + f.max);
      for (const Eigen::Vector2d& front : {Eigen::Vector2d(1, 0), Eigen::Vector2d(-1, 0),
                                           Eigen::Vector2d(0, 1), Eigen::Vector2d(0, -1)}) {
        SeatSlot s;
        s.furniture = static_cast<int>(i);
        s.resource = resource;
        s.front = front;
        s.edge = centre + 0.5 * Eigen::Vector2d(front.x() * size.x(), front.y() * size.y());
        s.height_m = f.seat_height_m;
        s.depth_m = std::abs(front.x()) > 0.5 ? size.x() : size.y();
        slots.push_back(s);
      }
      ++resource;
    }
  }
  return slots;
}

struct ActivityPlanner::State {
  double t = 0.0;  // when the next leg starts (for a pending action: its t_standing)
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double clip_s = 0.0;
  double yaw = 0.0;
  std::vector<Eigen::Vector2d> exit;  // to walk first: from a seat back to the free floor
  int pending = -1;                   // the action whose turn to the next leg is not yet known
  double speed_mps = 1.0;
};

ActivityPlanner::ActivityPlanner(const Room& room, ActivityPlannerOptions options)
    : room_(&room),
      grid_(room, 0.1, 0.3),
      stop_grid_(room, 0.1, 0.5),
      options_(std::move(options)),
      seats_(FindSeatSlots(room)) {}

bool ActivityPlanner::SeatFree(int resource, double t0, double t1) const {
  for (const Reservation& r : reservations_) {
    if (r.resource == resource && r.t0 < t1 && t0 < r.t1) return false;
  }
  return true;
}

bool ActivityPlanner::RandomWalk(double length_m, std::mt19937_64& rng,
                                 std::vector<Eigen::Vector2d>* points) {
  const size_t first = points->size() - 1;
  for (int attempt = 0; attempt < 60; ++attempt) {
    Eigen::Vector2d goal;
    if (!stop_grid_.RandomFree(rng, &goal)) return false;
    const auto path = grid_.Path(points->back(), goal);
    if (path.empty()) continue;
    points->insert(points->end(), path.begin() + 1, path.end());
    const FloorPath walk(std::vector<Eigen::Vector2d>(points->begin() + first, points->end()));
    if (walk.length() < length_m) continue;
    // Stop at the first point from `length_m` on that is well clear of the furniture (the
    // goal is), so that the strides into the stop keep off it.
    double d = length_m;
    while (d < walk.length() && !stop_grid_.Free(walk.At(d))) d += 0.1;
    const FloorPath cut = walk.Prefix(std::min(d, walk.length()));
    points->resize(first);
    points->insert(points->end(), cut.points.begin(), cut.points.end());
    return true;
  }
  return false;
}

void ActivityPlanner::FinishPending(double yaw_out, State* state, ActivityPlan* plan) {
  if (state->pending < 0) return;
  PlannedAction& a = plan->actions_[static_cast<size_t>(state->pending)];
  a.yaw_out = yaw_out;
  a.t1 =
      a.t_standing + TurnSeconds(AngleTo(a.yaw_hold, yaw_out), (a.step_from - a.position).norm());
  for (auto& leg : plan->legs_) {
    if (leg.action == state->pending) leg.t1 = a.t1;
  }
  state->t = a.t1;
  state->yaw = yaw_out;
  state->pending = -1;
}

void ActivityPlanner::StartAction(PlannedAction a, double hold_s, State* state,
                                  ActivityPlan* plan) {
  a.t0 = state->t;
  a.t_stand = a.t0 + TurnSeconds(AngleTo(a.yaw_in, a.yaw_hold), (a.step_from - a.position).norm());
  a.t_active = a.t_stand + BlendSeconds(a.pose.kind);
  a.t_release = a.t_active + hold_s;
  a.t_standing = a.t_release + BlendSeconds(a.pose.kind);
  a.t1 = a.t_standing;
  ActivityPlan::Leg leg;
  leg.t0 = a.t0;
  leg.t1 = a.t1;
  leg.clip_s = state->clip_s;
  leg.action = static_cast<int>(plan->actions_.size());
  plan->legs_.push_back(leg);
  plan->actions_.push_back(a);
  state->pending = leg.action;
  state->t = a.t_standing;
  state->position = a.step_from;
  state->yaw = a.yaw_hold;
}

namespace {

// The random parameters of an action of `kind`, all drawn whatever the kind (a fixed number of
// draws per action).
PlannedAction DrawAction(ActivityKind kind, std::mt19937_64& rng) {
  PlannedAction a;
  a.pose.kind = kind;
  a.pose.bend_rad = Uniform(rng, 0.8, 1.5);
  a.pose.reach = Uniform(rng, 0.0, 1.0) < 0.5;
  a.pose.crouch_height = Uniform(rng, 0.24, 0.31);
  a.pose.gesture =
      static_cast<Gesture>(std::uniform_int_distribution<int>(0, kGestureCount - 1)(rng));
  a.pose.phase = Uniform(rng, 0.0, 2 * M_PI);
  return a;
}

}  // namespace

void ActivityPlanner::Extend(int id, const Person& person, std::mt19937_64& rng, State* state,
                             ActivityPlan* plan) {
  const std::vector<ActivityKind>& kinds = options_.kinds;
  std::vector<ActivityKind> in_place;
  for (ActivityKind k : kinds) {
    if (k != ActivityKind::kSit) in_place.push_back(k);
  }
  if (in_place.empty()) in_place.push_back(ActivityKind::kStand);
  for (int guard = 0; state->t < options_.horizon_s && guard < 1000; ++guard) {
    const bool acts = !kinds.empty();
    ActivityKind kind = ActivityKind::kStand;
    if (acts) kind = kinds[std::uniform_int_distribution<size_t>(0, kinds.size() - 1)(rng)];
    const double walk_s =
        acts ? std::max(1.5, std::exponential_distribution<double>(1.0 / options_.interval_s)(rng))
             : options_.horizon_s - state->t + 2.0;
    const double hold_factor = Uniform(rng, 0.6, 1.4);
    const double turn = Uniform(rng, -1.0, 1.0);
    const double pick = Uniform(rng, 0.0, 1.0);
    PlannedAction action = DrawAction(kind, rng);
    std::vector<Eigen::Vector2d> route = {state->position};
    route.insert(route.end(), state->exit.begin(), state->exit.end());
    std::vector<Eigen::Vector2d> exit;
    bool seated = false;
    int reservation = -1;
    if (acts && kind == ActivityKind::kSit && !seats_.empty()) {
      // The seats in a random order (rotated), the first free one that can be reached.
      const size_t first = std::uniform_int_distribution<size_t>(0, seats_.size() - 1)(rng);
      for (size_t n = 0; n < seats_.size() && !seated; ++n) {
        const SeatSlot& slot = seats_[(first + n) % seats_.size()];
        const SitLayout layout = person.SitLayoutFor(slot.height_m);
        const double inset =
            std::clamp(layout.edge_ahead_m, 0.12, std::max(0.12, slot.depth_m - 0.1));
        const Eigen::Vector2d pelvis = slot.edge - inset * slot.front;
        const Eigen::Vector2d stance = pelvis + layout.stance_ahead_m * slot.front;
        auto clear = [&](const Eigen::Vector2d& p) {
          if (p.x() < 0.25 || p.y() < 0.25 || p.x() > room_->width_m - 0.25 ||
              p.y() > room_->depth_m - 0.25)
            return false;
          for (size_t f = 0; f < room_->furniture.size(); ++f) {
            const double margin = static_cast<int>(f) == slot.furniture ? 0.04 : 0.15;
            if (DistanceTo(room_->furniture[f], p) < margin) return false;
          }
          return true;
        };
        // The walk ends kStepBack_m in front of the stance, facing the seat, so that the
        // strides keep off it; the way there from the free floor (the path grid's) is clear.
        Eigen::Vector2d approach = stance;
        bool found = false;
        for (double d = kStepBack_m; d <= 1.5 && !found; d += 0.05) {
          approach = stance + d * slot.front;
          if (!grid_.Free(approach)) continue;
          found = true;
          for (double e = 0.0; e <= d && found; e += 0.05) found = clear(stance + e * slot.front);
        }
        if (!found) continue;
        const auto path = grid_.Path(route.back(), approach);
        if (path.empty()) continue;
        const Eigen::Vector2d step_from = stance + kStepBack_m * slot.front;
        std::vector<Eigen::Vector2d> candidate = route;
        candidate.insert(candidate.end(), path.begin() + 1, path.end());
        if ((candidate.back() - approach).norm() > 1e-9) candidate.push_back(approach);
        if ((candidate.back() - step_from).norm() > 1e-9) candidate.push_back(step_from);
        const double arrive = state->t + 1.0 + FloorPath(candidate).length() / state->speed_mps;
        const double hold = 1.5 * hold_factor * options_.duration_s;
        if (!SeatFree(slot.resource, arrive - 2.0, arrive + hold + 8.0)) continue;
        route = std::move(candidate);
        exit = {approach};
        action.position = stance;
        action.step_from = step_from;
        action.yaw_hold = std::atan2(slot.front.y(), slot.front.x());
        action.seat_furniture = slot.furniture;
        action.seat_pelvis = pelvis;
        action.pose.seat_height_m = slot.height_m;
        reservations_.push_back({slot.resource, id, 0.0, 0.0});
        reservation = static_cast<int>(reservations_.size()) - 1;
        seated = true;
      }
    }
    if (acts && kind == ActivityKind::kSit && !seated) {
      kind = in_place[std::min(in_place.size() - 1, static_cast<size_t>(pick * in_place.size()))];
      action.pose.kind = kind;
    }
    if (!seated) {
      RandomWalk(walk_s * state->speed_mps, rng, &route);
      action.position = action.step_from = route.back();
    }
    // Drop repeated points; a leg of no length is no leg.
    std::vector<Eigen::Vector2d> points;
    for (const auto& p : route) {
      if (points.empty() || (p - points.back()).norm() > 1e-9) points.push_back(p);
    }
    const FloorPath path(points);
    const bool moves = path.length() > 1e-3;
    FinishPending(moves ? path.Yaw(0.0) : state->yaw, state, plan);
    if (moves) {
      ActivityPlan::Leg leg;
      leg.t0 = state->t;
      leg.t1 = state->t + path.length() / state->speed_mps;
      leg.clip_s = state->clip_s;
      leg.path = path;
      plan->legs_.push_back(leg);
      state->t = leg.t1;
      state->clip_s += leg.t1 - leg.t0;
      state->position = path.points.back();
      state->yaw = path.Yaw(path.length());
    }
    state->exit = exit;
    if (!acts) break;  // walking only: one long walk
    action.yaw_in = state->yaw;
    if (!seated) {
      const double spread = kind == ActivityKind::kGesture ? 1.2 : 0.6;
      action.yaw_hold = state->yaw + spread * turn;
    }
    const double hold = (seated ? 1.5 : 1.0) * hold_factor * options_.duration_s;
    StartAction(action, hold, state, plan);
    if (reservation >= 0) {
      const PlannedAction& a = plan->actions_.back();
      reservations_[static_cast<size_t>(reservation)].t0 = a.t0 - 0.5;
      reservations_[static_cast<size_t>(reservation)].t1 = a.t_standing + 2.0;
    }
  }
}

ActivityPlan ActivityPlanner::Plan(int id, const Person& person, const Eigen::Vector2d& start,
                                   double speed_mps, double clip_offset_s, std::mt19937_64& rng) {
  reservations_.erase(std::remove_if(reservations_.begin(), reservations_.end(),
                                     [id](const Reservation& r) { return r.person == id; }),
                      reservations_.end());
  ActivityPlan plan;
  plan.speed_mps_ = speed_mps;
  State state;
  state.position = start;
  state.clip_s = clip_offset_s;
  state.speed_mps = speed_mps;
  Extend(id, person, rng, &state, &plan);
  if (state.pending >= 0) {
    FinishPending(plan.actions_[static_cast<size_t>(state.pending)].yaw_hold, &state, &plan);
  }
  if (plan.legs_.empty()) {  // nowhere to go: standing still
    ActivityPlan::Leg leg;
    leg.t1 = options_.horizon_s;
    leg.clip_s = clip_offset_s;
    leg.path = FloorPath({start});
    plan.legs_.push_back(leg);
  }
  return plan;
}

bool ActivityPlanner::AddStop(int id, const Person& person, const Eigen::Vector2d& spot,
                              double at_s, double face_yaw, double hold_s, double keep_until_s,
                              std::mt19937_64& rng, ActivityPlan* plan, double* standing_s) {
  const double speed = plan->speed_mps_;
  // A time to leave the plan: walking, on the free floor, after `keep_until_s`.
  auto leave_at = [&](double t, double* found) {
    for (; t >= std::max(keep_until_s, 0.0) - 1e-9; t -= 0.1) {
      if (t > plan->end_s()) continue;
      size_t i = 0;
      while (i + 1 < plan->legs_.size() && plan->legs_[i].t1 <= t) ++i;
      const auto& leg = plan->legs_[i];
      if (leg.action >= 0 || t < leg.t0) continue;
      if (!grid_.Free(leg.path.At(speed * (t - leg.t0)))) continue;
      *found = t;
      return true;
    }
    return false;
  };
  double t_cut = 0.0;
  if (!leave_at(at_s - 5.0, &t_cut) && !leave_at(at_s, &t_cut)) return false;
  // Leave so as to arrive a little before `at_s`.
  for (int iteration = 0; iteration < 6; ++iteration) {
    const auto path = grid_.Path(plan->At(t_cut).position, spot);
    if (path.empty()) return false;
    const double arrive = t_cut + FloorPath(path).length() / speed + 1.0;
    double want = t_cut;
    if (arrive > at_s) {
      want = t_cut - (arrive - at_s) - 0.5;
    } else if (arrive < at_s - 4.0) {
      want = t_cut + 0.8 * (at_s - 2.0 - arrive);
    } else {
      break;
    }
    double t = 0.0;
    if (!leave_at(std::max(want, 0.0), &t) || std::abs(t - t_cut) < 0.05) break;
    t_cut = t;
  }
  const std::vector<Eigen::Vector2d> path = grid_.Path(plan->At(t_cut).position, spot);
  if (path.empty()) return false;
  // Cut the plan at t_cut.
  size_t i = 0;
  while (i + 1 < plan->legs_.size() && plan->legs_[i].t1 <= t_cut) ++i;
  ActivityPlan::Leg& leg = plan->legs_[i];
  State state;
  state.speed_mps = speed;
  state.t = t_cut;
  state.clip_s = leg.clip_s + (t_cut - leg.t0);
  leg.path = leg.path.Prefix(speed * (t_cut - leg.t0));
  leg.t1 = t_cut;
  state.position = leg.path.points.back();
  state.yaw = leg.path.Yaw(leg.path.length());
  plan->legs_.resize(i + 1);
  if (leg.path.length() <= 1e-3) {
    plan->legs_.pop_back();
    if (!plan->legs_.empty()) {
      // Right after an action: it turns to the new leg.
      const auto& before = plan->legs_.back();
      state.pending = before.action;
      if (state.pending >= 0) {
        const PlannedAction& a = plan->actions_[static_cast<size_t>(state.pending)];
        state.t = a.t_standing;
        state.yaw = a.yaw_hold;
      }
    }
  }
  int kept = 0;
  for (const auto& l : plan->legs_) kept = std::max(kept, l.action + 1);
  const double removed_from = kept < static_cast<int>(plan->actions_.size())
                                  ? plan->actions_[static_cast<size_t>(kept)].t0
                                  : 1e18;
  plan->actions_.resize(static_cast<size_t>(kept));
  reservations_.erase(std::remove_if(reservations_.begin(), reservations_.end(),
                                     [&](const Reservation& r) {
                                       return r.person == id && r.t0 >= removed_from - 0.5 - 1e-9;
                                     }),
                      reservations_.end());
  // The walk to the spot and the stop.
  std::vector<ActivityKind> in_place;
  for (ActivityKind k : options_.kinds) {
    if (k != ActivityKind::kSit) in_place.push_back(k);
  }
  if (in_place.empty()) in_place.push_back(ActivityKind::kStand);
  const ActivityKind kind =
      in_place[std::uniform_int_distribution<size_t>(0, in_place.size() - 1)(rng)];
  PlannedAction action = DrawAction(kind, rng);
  action.near_camera = true;
  std::vector<Eigen::Vector2d> route = {state.position};
  route.insert(route.end(), path.begin() + 1, path.end());
  const FloorPath walk(route);
  const bool moves = walk.length() > 1e-3;
  FinishPending(moves ? walk.Yaw(0.0) : state.yaw, &state, plan);
  if (moves) {
    ActivityPlan::Leg l;
    l.t0 = state.t;
    l.t1 = state.t + walk.length() / speed;
    l.clip_s = state.clip_s;
    l.path = walk;
    plan->legs_.push_back(l);
    state.t = l.t1;
    state.clip_s += l.t1 - l.t0;
    state.yaw = walk.Yaw(walk.length());
  }
  action.position = action.step_from = spot;
  action.yaw_in = state.yaw;
  action.yaw_hold = face_yaw;
  // Hold from arrival until `hold_s` after `at_s`, at least `hold_s` in all.
  const double active =
      state.t + TurnSeconds(AngleTo(action.yaw_in, face_yaw)) + BlendSeconds(kind);
  StartAction(action, std::max(hold_s, at_s + hold_s - active), &state, plan);
  if (standing_s != nullptr) *standing_s = plan->actions_.back().t_stand;
  Extend(id, person, rng, &state, plan);
  if (state.pending >= 0) {
    FinishPending(plan->actions_[static_cast<size_t>(state.pending)].yaw_hold, &state, plan);
  }
  return true;
}

}  // namespace hybridmap::sim
