#include "pomona/plan/pick_planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>

#include "pomona/error.hpp"
#include "util/index.hpp"
#include "util/rng.hpp"

namespace pomona::plan {

using util::item;

bool PlanOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!start_m.allFinite()) return fail("start_m must be finite");
  if (!(speed_m_s > 0)) return fail("speed_m_s must be positive");
  if (exact_max_fruits < 0 || exact_max_fruits > 16) return fail("exact_max_fruits must be in 0..16");
  if (improve_rounds < 0) return fail("improve_rounds must be >= 0");
  if (!(s002_sigma_m > 0)) return fail("s002_sigma_m must be positive");
  if (s001_max_fruits < 0 || s001_max_fruits > 14)
    return fail("s001_max_fruits must be in 0..14 (its table has 100 x 2^n states)");
  if (s001_episodes < 1 || s001_episodes > 10000000) return fail("s001_episodes must be in 1..1e7");
  return true;
}

double pathLength(const std::vector<PickTarget>& t, const std::vector<int>& order, const Eigen::Vector3d& start) {
  double len = 0;
  Eigen::Vector3d at = start;
  for (int i : order) len += (item(t, i).position_m - at).norm(), at = item(t, i).position_m;
  return len;
}

bool respectsPrecedence(const std::vector<PickTarget>& t, const std::vector<int>& order) {
  std::vector<int> pos(t.size(), -1);
  for (size_t k = 0; k < order.size(); ++k) item(pos, order[k]) = static_cast<int>(k);
  for (int i : order)
    for (int p : item(t, i).pick_after)
      if (item(pos, p) < 0 || item(pos, p) > item(pos, i)) return false;
  return true;
}

namespace {

using Clock = std::chrono::steady_clock;

// Validates, then decides which targets can be picked: reachable, finite, every predecessor
// pickable, no precedence cycle. Returns their indices; fills plan->skipped for the rest.
std::vector<int> pickable(const std::vector<PickTarget>& t, const PlanOptions& o, PickPlan* plan) {
  std::string why;
  if (!o.IsValid(&why)) throw Error("plan options: " + why);
  std::set<std::string> ids;
  for (size_t i = 0; i < t.size(); ++i) {
    if (!t[i].id.empty() && !ids.insert(t[i].id).second) throw Error("plan: duplicate fruit id '" + t[i].id + "'");
    for (int p : t[i].pick_after)
      if (p < 0 || static_cast<size_t>(p) >= t.size() || static_cast<size_t>(p) == i)
        throw Error("plan: fruit '" + t[i].id + "' has pick_after index " + std::to_string(p) + " out of range");
  }
  const size_t n = t.size();
  std::vector<int> state(n, 1);  // 1 = pickable so far
  std::vector<std::string> reason(n);
  for (size_t i = 0; i < n; ++i) {
    if (!t[i].reachable)
      state[i] = 0, reason[i] = t[i].reason.empty() ? "unreachable" : t[i].reason;
    else if (!t[i].position_m.allFinite())
      state[i] = 0, reason[i] = "position is not finite";
  }
  for (bool changed = true; changed;) {  // a fruit waiting on an unpickable one is unpickable
    changed = false;
    for (size_t i = 0; i < n; ++i) {
      if (!state[i]) continue;
      for (int p : t[i].pick_after)
        if (!item(state, p)) {
          state[i] = 0, reason[i] = "waits on '" + item(t, p).id + "', which cannot be picked", changed = true;
          break;
        }
    }
  }
  // Kahn's algorithm over pickable fruits: whatever is left is on a precedence cycle.
  std::vector<int> indeg(n, 0);
  for (size_t i = 0; i < n; ++i)
    if (state[i]) indeg[i] = static_cast<int>(t[i].pick_after.size());
  std::vector<int> ready, done(n, 0);
  for (size_t i = 0; i < n; ++i)
    if (state[i] && indeg[i] == 0) ready.push_back(static_cast<int>(i));
  while (!ready.empty()) {
    const int k = ready.back();
    ready.pop_back();
    item(done, k) = 1;
    for (size_t i = 0; i < n; ++i)
      if (state[i] && !done[i])
        for (int p : t[i].pick_after)
          if (p == k && --indeg[i] == 0) ready.push_back(static_cast<int>(i));
  }
  std::vector<int> out;
  for (size_t i = 0; i < n; ++i) {
    if (state[i] && !done[i]) state[i] = 0, reason[i] = "blocked in a cycle of fruits that block each other";
    if (state[i])
      out.push_back(static_cast<int>(i));
    else
      plan->skipped.push_back({t[i].id, reason[i]});
  }
  return out;
}

void finish(const std::vector<PickTarget>& t, const PlanOptions& o, PickPlan* p, Clock::time_point t0) {
  p->path_length_m = pathLength(t, p->order, o.start_m);
  p->time_s = p->path_length_m / o.speed_m_s;
  p->precedence_ok = respectsPrecedence(t, p->order);
  p->planning_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Held-Karp over the pickable subset with precedence masks.
std::vector<int> heldKarp(const std::vector<PickTarget>& t, const std::vector<int>& idx, const Eigen::Vector3d& start) {
  const int m = static_cast<int>(idx.size());
  std::vector<int> local(t.size(), -1);
  for (int k = 0; k < m; ++k) item(local, item(idx, k)) = k;
  std::vector<unsigned> need(static_cast<size_t>(m), 0);
  for (int k = 0; k < m; ++k)
    for (int p : item(t, item(idx, k)).pick_after) item(need, k) |= 1u << item(local, p);
  // The distances once (the DP reads each 2^m times), the same arithmetic as per step.
  std::vector<double> dist(static_cast<size_t>(m) * m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b)
      dist[static_cast<size_t>(a) * m + b] =
          (item(t, item(idx, a)).position_m - item(t, item(idx, b)).position_m).norm();
  const size_t full = size_t(1) << m;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> dp(full * static_cast<size_t>(m), inf);
  std::vector<signed char> prev(full * static_cast<size_t>(m), -1);
  for (int k = 0; k < m; ++k)
    if (item(need, k) == 0) dp[(size_t(1) << k) * m + k] = (item(t, item(idx, k)).position_m - start).norm();
  // Only a mask's own members can end its path (dp is infinite elsewhere), and only the others
  // extend it: both walked as set bits, in increasing order as before.
  for (size_t mask = 1; mask < full; ++mask)
    for (size_t js = mask; js; js &= js - 1) {
      const int j = __builtin_ctzll(js);
      const double c = dp[mask * m + j];
      if (c == inf) continue;
      const double* dj = &dist[static_cast<size_t>(j) * m];
      for (size_t ks = ~mask & (full - 1); ks; ks &= ks - 1) {
        const int k = __builtin_ctzll(ks);
        if (need[static_cast<size_t>(k)] & ~mask) continue;
        const size_t nm = mask | (size_t(1) << k);
        const double v = c + dj[k];
        if (v < dp[nm * m + k]) dp[nm * m + k] = v, prev[nm * m + k] = static_cast<signed char>(j);
      }
    }
  int last = 0;
  for (int j = 1; j < m; ++j)
    if (dp[(full - 1) * m + j] < dp[(full - 1) * m + last]) last = j;
  std::vector<int> order;
  for (size_t mask = full - 1; last >= 0;) {
    order.push_back(item(idx, last));
    const int p = prev[mask * m + last];
    mask &= ~(size_t(1) << last);
    last = p;
  }
  std::reverse(order.begin(), order.end());
  return order;
}

// Nearest neighbour among the fruits whose predecessors are all picked.
std::vector<int> nearestNeighbour(const std::vector<PickTarget>& t, const std::vector<int>& idx,
                                  const Eigen::Vector3d& start) {
  std::vector<int> order;
  std::vector<bool> picked(t.size(), false), pending(t.size(), false);
  for (int i : idx) item(pending, i) = true;
  Eigen::Vector3d at = start;
  for (size_t step = 0; step < idx.size(); ++step) {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int i : idx) {
      if (!item(pending, i)) continue;
      bool ok = true;
      for (int p : item(t, i).pick_after) ok &= item(picked, p);
      const double dd = (item(t, i).position_m - at).norm();
      if (ok && dd < bd) bd = dd, best = i;
    }
    order.push_back(best);
    item(picked, best) = true, item(pending, best) = false;
    at = item(t, best).position_m;
  }
  return order;
}

// 2-opt (segment reversal) and Or-opt (move a run of 1-3) until no move helps.
void improve(const std::vector<PickTarget>& t, std::vector<int>* order, const PlanOptions& o) {
  const int n = static_cast<int>(order->size());
  if (n < 3) return;
  auto pos = [&](int k) -> const Eigen::Vector3d& { return k < 0 ? o.start_m : item(t, item(*order, k)).position_m; };
  auto dist = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).norm(); };
  for (int round = 0; round < o.improve_rounds; ++round) {
    bool better = false;
    for (int i = 0; i < n - 1; ++i)
      for (int j = i + 1; j < n; ++j) {
        // Reverse order[i..j]: edges (i-1, i) and (j, j+1) become (i-1, j) and (i, j+1).
        const double before = dist(pos(i - 1), pos(i)) + (j + 1 < n ? dist(pos(j), pos(j + 1)) : 0);
        const double after = dist(pos(i - 1), pos(j)) + (j + 1 < n ? dist(pos(i), pos(j + 1)) : 0);
        if (after >= before - 1e-12) continue;
        std::reverse(order->begin() + i, order->begin() + j + 1);
        if (respectsPrecedence(t, *order))
          better = true;
        else
          std::reverse(order->begin() + i, order->begin() + j + 1);
      }
    for (int len = 1; len <= 3; ++len)
      for (int i = 0; i + len <= n; ++i) {
        // Take the run order[i, i+len) out, then try it between every pair of the rest.
        std::vector<int> rest(order->begin(), order->begin() + i);
        rest.insert(rest.end(), order->begin() + i + len, order->end());
        const std::vector<int> run(order->begin() + i, order->begin() + i + len);
        auto at = [&](int k) -> const Eigen::Vector3d& {
          return k < 0 ? o.start_m : item(t, item(rest, k)).position_m;
        };
        const Eigen::Vector3d& first = item(t, run.front()).position_m;
        const Eigen::Vector3d& last = item(t, run.back()).position_m;
        const int m = static_cast<int>(rest.size());
        const double removed = dist(at(i - 1), first) + (i < m ? dist(last, at(i)) - dist(at(i - 1), at(i)) : 0);
        for (int j = -1; j < m; ++j) {  // insert after rest[j]
          if (j == i - 1) continue;
          const double added = dist(at(j), first) + (j + 1 < m ? dist(last, at(j + 1)) - dist(at(j), at(j + 1)) : 0);
          if (added >= removed - 1e-12) continue;
          std::vector<int> cand(rest);
          cand.insert(cand.begin() + j + 1, run.begin(), run.end());
          if (!respectsPrecedence(t, cand)) continue;
          *order = std::move(cand);
          better = true;
          break;
        }
      }
    if (!better) break;
  }
}

}  // namespace

PickPlan planPicking(const std::vector<PickTarget>& t, const PlanOptions& o) {
  const auto t0 = Clock::now();
  PickPlan p;
  const std::vector<int> idx = pickable(t, o, &p);
  if (static_cast<int>(idx.size()) <= o.exact_max_fruits) {
    p.method = "held-karp";
    if (!idx.empty()) p.order = heldKarp(t, idx, o.start_m);
  } else {
    p.method = "nn+2opt+oropt";
    p.order = nearestNeighbour(t, idx, o.start_m);
    improve(t, &p.order, o);
  }
  finish(t, o, &p, t0);
  return p;
}

PickPlan planS002(const std::vector<PickTarget>& t, const PlanOptions& o) {
  const auto t0 = Clock::now();
  PickPlan p;
  p.method = "s002";
  const std::vector<int> idx = pickable(t, o, &p);
  // Clusters (noise: one cluster per fruit), weighted by the Gaussian of the centroid's
  // distance from the camera (eq. 7), highest weight (nearest) first.
  std::map<long, std::vector<int>> clusters;
  for (int i : idx) clusters[item(t, i).cluster >= 0 ? item(t, i).cluster : -1 - i].push_back(i);
  struct C {
    double weight;
    Eigen::Vector3d centroid;
    std::vector<int> members;
  };
  std::vector<C> cs;
  for (auto& [key, m] : clusters) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int i : m) c += item(t, i).position_m;
    c /= double(m.size());
    cs.push_back({std::exp(-(c - o.start_m).squaredNorm() / (2 * o.s002_sigma_m * o.s002_sigma_m)), c, m});
  }
  std::stable_sort(cs.begin(), cs.end(), [](const C& a, const C& b) { return a.weight > b.weight; });
  for (auto& c : cs) {
    // Outermost first: farthest from the cluster centroid (ties: nearer the camera).
    std::stable_sort(c.members.begin(), c.members.end(), [&](int a, int b) {
      const double da = (item(t, a).position_m - c.centroid).norm(), db = (item(t, b).position_m - c.centroid).norm();
      if (std::abs(da - db) > 1e-9) return da > db;
      return item(t, a).position_m.z() < item(t, b).position_m.z();
    });
    p.order.insert(p.order.end(), c.members.begin(), c.members.end());
  }
  finish(t, o, &p, t0);
  return p;
}

PickPlan planSequential(const std::vector<PickTarget>& t, const PlanOptions& o) {
  const auto t0 = Clock::now();
  PickPlan p;
  p.method = "sequential";
  p.order = pickable(t, o, &p);
  std::stable_sort(p.order.begin(), p.order.end(), [&](int a, int b) {  // image rows top to bottom, then columns
    const auto &pa = item(t, a).pixel, &pb = item(t, b).pixel;
    return pa.y() != pb.y() ? pa.y() < pb.y() : pa.x() < pb.x();
  });
  finish(t, o, &p, t0);
  return p;
}

PickPlan planRandom(const std::vector<PickTarget>& t, const PlanOptions& o) {
  const auto t0 = Clock::now();
  PickPlan p;
  p.method = "random";
  p.order = pickable(t, o, &p);
  Rng rng(o.seed);
  for (size_t i = p.order.size(); i > 1; --i)
    std::swap(p.order[i - 1], p.order[static_cast<size_t>(rng.uniform() * i)]);
  finish(t, o, &p, t0);
  return p;
}

namespace {

// Paper s001's picking task as a grid world: a 10 x 10 grid over the fruits' extent (x right,
// y down), the agent starting lower right; actions left, right, up, down and pick; rewards
// +10 for a pick, -5 for picking an empty cell, -1 per move and -10 for moving away from a cell
// whose fruit still hangs (it knocks it). The Q table has one entry per cell, set of picked
// fruits and action, so it is learnt for at most s001_max_fruits fruits.
class S001GridWorld {
 public:
  static constexpr int G = 10, A = 5, kPick = 4;

  S001GridWorld(const std::vector<PickTarget>& t, const std::vector<int>& idx, std::uint64_t seed)
      : n_(static_cast<int>(idx.size())), all_((1 << n_) - 1), max_steps_(40 * (n_ + 1) * G), rng_(seed) {
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (int i : idx) {
      const Eigen::Vector3d& q = item(t, i).position_m;
      x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x()), y0 = std::min(y0, q.y()), y1 = std::max(y1, q.y());
    }
    auto cellOf = [&](double v, double lo, double hi) {
      return hi > lo ? std::clamp(static_cast<int>((v - lo) / (hi - lo) * G), 0, G - 1) : G / 2;
    };
    for (int i : idx) {
      const Eigen::Vector3d& q = item(t, i).position_m;
      cell_.push_back(cellOf(q.y(), y0, y1) * G + cellOf(q.x(), x0, x1));
    }
    Q_.assign(static_cast<size_t>(G * G) * (static_cast<size_t>(all_) + 1) * A, 0.f);
  }

  // Epsilon-greedy Q-learning (eq. 8: Q += alpha (r + gamma max Q' - Q)).
  void learn(int episodes) {
    const double alpha = 0.005, gamma = 0.9, epsilon = 0.1;
    for (int e = 0; e < episodes && n_ > 0; ++e) {
      int c = kStart, mask = 0;
      for (int s = 0; s < max_steps_ && mask != all_; ++s) {
        const int a = rng_.chance(epsilon) ? rng_.integer(0, A - 1) : greedy(c, mask);
        int nc = c, nmask = mask, picked;
        const double r = step(&nc, &nmask, a, &picked);
        float next = 0;
        if (nmask != all_) {
          next = q(nc, nmask, 0);
          for (int b = 1; b < A; ++b) next = std::max(next, q(nc, nmask, b));
        }
        q(c, mask, a) += static_cast<float>(alpha * (r + gamma * next - q(c, mask, a)));
        c = nc, mask = nmask;
      }
    }
  }

  // The learnt route: the greedy policy's picks in order (positions in idx); *picked_mask
  // holds who was picked.
  std::vector<int> route(int* picked_mask) {
    std::vector<int> order;
    int c = kStart, mask = 0;
    for (int s = 0; s < max_steps_ && mask != all_; ++s) {
      int picked;
      step(&c, &mask, greedy(c, mask), &picked);
      if (picked >= 0) order.push_back(picked);
    }
    *picked_mask = mask;
    return order;
  }

 private:
  static constexpr int kStart = (G - 1) * G + (G - 1);

  float& q(int c, int mask, int a) { return Q_[(static_cast<size_t>(mask) * G * G + c) * A + a]; }

  int hanging(int c, int mask) const {  // first unpicked fruit in cell c, or -1
    for (int k = 0; k < n_; ++k)
      if (!(mask >> k & 1) && item(cell_, k) == c) return k;
    return -1;
  }

  // One step: returns the reward; updates cell, mask and the fruit picked (or -1).
  double step(int* c, int* mask, int a, int* picked) const {
    *picked = -1;
    if (a == kPick) {
      const int k = hanging(*c, *mask);
      if (k < 0) return -5.0;
      *mask |= 1 << k, *picked = k;
      return 10.0;
    }
    const int r = *c / G, col = *c % G;
    const int nr = std::clamp(r + (a == 3) - (a == 2), 0, G - 1), nc = std::clamp(col + (a == 1) - (a == 0), 0, G - 1);
    const double knock = hanging(*c, *mask) >= 0 && (nr * G + nc) != *c ? -10.0 : 0.0;
    *c = nr * G + nc;
    return -1.0 + knock;
  }

  int greedy(int c, int mask) {  // ties broken at random
    int best = 0;
    for (int a = 1; a < A; ++a)
      if (q(c, mask, a) > q(c, mask, best) || (q(c, mask, a) == q(c, mask, best) && rng_.chance(0.5))) best = a;
    return best;
  }

  int n_, all_, max_steps_;
  std::vector<int> cell_;  // per fruit
  std::vector<float> Q_;
  Rng rng_;
};

}  // namespace

PickPlan planS001(const std::vector<PickTarget>& t, const PlanOptions& o) {
  const auto t0 = Clock::now();
  PickPlan p;
  p.method = "s001";
  const std::vector<int> idx = pickable(t, o, &p);
  const int n = static_cast<int>(idx.size());
  if (n > o.s001_max_fruits) {
    for (int i : idx)
      p.skipped.push_back({item(t, i).id, "s001 does not run on " + std::to_string(n) +
                                              " fruits (its Q table has 100 x 2^n states; s001_max_fruits " +
                                              std::to_string(o.s001_max_fruits) + ")"});
    finish(t, o, &p, t0);
    return p;
  }
  S001GridWorld world(t, idx, o.seed);
  world.learn(o.s001_episodes);
  int mask = 0;
  for (int k : world.route(&mask)) p.order.push_back(item(idx, k));
  for (int k = 0; k < n; ++k)
    if (!(mask >> k & 1)) p.skipped.push_back({item(t, item(idx, k)).id, "s001's policy never picks it"});
  finish(t, o, &p, t0);
  return p;
}

}  // namespace pomona::plan
