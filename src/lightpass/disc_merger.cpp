// PencilTracer::DiscMerger (pencil_tracer.h): neighbouring pencils' wide confusion discs laid
// as one deposit.
#include <algorithm>
#include <cmath>

#include "lightpass/pencil.h"
#include "lightpass/pencil_tracer.h"

namespace penumbra {

// Wide discs merged (the option disc_merge). Under a wide luminaire a pencil's caustic deposit
// is the luminaire's image, a disc of semi-axes rho, convolved with the pencil's own
// footprint, whose sigma is about the pencils' spacing; a shadow line's O is the same disc
// behind its apex. Where rho is tens of spacings, every pencil writes the whole disc's texels
// while its neighbours write nearly the same disc a spacing away. In plate5-crystal, a
// luminaire inside a glass icosahedron whose facets throw discs a fifth of the room across,
// caustic discs made 83% of the light pass's 3.2e9 texel writes at 2^16 light rays.
//
// The sum of n deposits with weights w_i at points p_i, footprint covariances S_i and one disc
// D is D convolved with the sum of the w_i Gaussians G(S_i) about the p_i. One deposit at the
// weighted mean p, with covariance sum_i w_i (S_i + (p_i - p)(p_i - p)^T) / sum_i w_i, has the
// same power, mean and second moments. The two differ from the fourth moments on, by terms of
// order (spread / rho)^2 that lie at the disc's rim, which the footprints blur anyway. So
// deposits are merged where:
// - the disc dominates: rho is at least merge_dominance (4) footprint sigmas, so the deposit
//   has the disc's shape;
// - they lie within merge_spread (1/8) rho of the group's first deposit;
// - their discs are alike: second moments within merge_disc_change (25%) of the first's, about
//   12% in radius, so the merged disc (their mean second moments) is each of theirs to about
//   as much as the spread;
// - they are on one flat chart (a quad or a polygon, where the mean point lies on the surface);
// - they have no perspective, and pieces (caustic or shadow) merge only with pieces whose
//   windows face within merge_window_change of theirs, by their disc vectors (a window is set
//   in its disc's own coordinates).
// Caustics and O merge apart (DiscMerger::Group::shadow), O only in the ratio form: U stays
// every line's own, and O / U still cancels U's lattice where O is that wide, since O there is
// smooth on its own. Power is kept exactly, and walls are looked for once per merged deposit,
// at its point.
//
// The merger keeps up to merge_open_groups (128) groups open: one pencil through a crystal
// leaves a dozen deposits in as many places (each deposit scans the open groups, so more cost
// time). A deposit joins the first that accepts it, or else opens one, laying the group joined
// longest ago if all are taken. A band's deposits arrive block by block (8 x 8 cells,
// light_pass.cpp), in the order of the block's cells and of each cell's quadtree, so a group
// holds neighbouring pencils of several rows. docs/options.md gives the splats saved.
// What merging costs in accuracy does not shrink with more light rays (it is set by rho, not
// by the spacing); docs/options.md gives what it was measured at.
namespace {

// The second moments (xx, xy, yy) in the frame (s, t) of the pair of vectors a, b: a a^T + b b^T.
struct Moments {
    double xx = 0, xy = 0, yy = 0;
    Moments(Vec3 a, Vec3 b, Vec3 s, Vec3 t) {
        double a1 = dot(a, s), a2 = dot(a, t), b1 = dot(b, s), b2 = dot(b, t);
        xx = a1 * a1 + b1 * b1;
        xy = a1 * a2 + b1 * b2;
        yy = a2 * a2 + b2 * b2;
    }
};

}  // namespace

bool PencilTracer::DiscMerger::offer(int map, const Hit& hit, Vec3 n, Rgb power,
                                     const FootprintPair& fp, const FootprintPair& disc,
                                     Tally& tally, bool shadow) {
    const PencilTracer& tr = tracer_;
    if (size_t(map) >= tr.flat_map_.size() || !tr.flat_map_[size_t(map)]) return false;
    if (disc.perspective != 0 || disc.tan_beta != 0) return false;
    const bool piece = disc.window_x != 0 || disc.window_y != 0;
    const double w = power.x + power.y + power.z;
    if (!(w > 0)) return false;
    const LightPassTuning& tuning = tr.tuning_;
    // The disc must dominate the footprint (its minor semi-axis rho against the footprint's
    // larger sigma), whichever group it joins.
    const double rho = minor_sigma(disc);
    if (!(rho > 0) || !(rho >= tuning.merge_dominance * major_sigma(fp))) return false;
    auto join = [&](Group& g, double x, double y) {
        Moments f(fp.a, fp.b, g.s, g.t), d(disc.a, disc.b, g.s, g.t);
        g.w += w;
        g.x += w * x;
        g.y += w * y;
        g.xx += w * (x * x + f.xx);
        g.xy += w * (x * y + f.xy);
        g.yy += w * (y * y + f.yy);
        g.dxx += w * d.xx;
        g.dxy += w * d.xy;
        g.dyy += w * d.yy;
        g.sa += disc.a * w;
        g.sb += disc.b * w;
        g.swx += w * disc.window_x;
        g.swy += w * disc.window_y;
        g.power += power;
    };
    const uint64_t now = ++offers_;
    for (Group& g : open_) {
        if (g.map != map || g.piece != piece || g.shadow != shadow) continue;
        if (shadow && g.row != row_) continue;
        if (piece && (disc.window_x - g.window_x) * (disc.window_x - g.window_x) +
                             (disc.window_y - g.window_y) * (disc.window_y - g.window_y) >
                         tuning.merge_window_change * tuning.merge_window_change)
            continue;
        Vec3 off = hit.p - g.hit.p;
        double x = dot(off, g.s), y = dot(off, g.t);
        if (x * x + y * y > g.limit2) continue;
        Moments d(disc.a, disc.b, g.s, g.t);
        double change = piece ? length_squared(disc.a - g.ea) + length_squared(disc.b - g.eb)
                              : (d.xx - g.axx) * (d.xx - g.axx) +
                                    2 * (d.xy - g.axy) * (d.xy - g.axy) +
                                    (d.yy - g.ayy) * (d.yy - g.ayy);
        if (change > g.tolerance2) continue;
        join(g, x, y);
        g.last_joined = now;
        return true;
    }
    Frame frame(n);
    Moments d(disc.a, disc.b, frame.s, frame.t);
    // Room for a new group: the one joined longest ago is laid and its slot taken.
    Group* slot = nullptr;
    if (open_.size() >= size_t(std::max(1, tuning.merge_open_groups))) {
        slot = &*std::min_element(open_.begin(), open_.end(), [](const Group& a, const Group& b) {
            return a.last_joined < b.last_joined;
        });
        lay(*slot, tally);
    }
    Group g;
    g.map = map;
    g.shadow = shadow;
    g.row = row_;
    g.hit = hit;
    g.n = n;
    g.s = frame.s;
    g.t = frame.t;
    g.limit2 = tuning.merge_spread * tuning.merge_spread * rho * rho;
    g.axx = d.xx;
    g.axy = d.xy;
    g.ayy = d.yy;
    g.piece = piece;
    g.window_x = disc.window_x;
    g.window_y = disc.window_y;
    g.ea = disc.a;
    g.eb = disc.b;
    // For pieces the vectors' change against their size (half the second moments' change
    // allowed, as the moments change twice as fast), for whole discs the second moments'.
    g.tolerance2 = tuning.merge_disc_change * tuning.merge_disc_change *
                   (piece ? 0.25 * (length_squared(disc.a) + length_squared(disc.b))
                          : d.xx * d.xx + 2 * d.xy * d.xy + d.yy * d.yy);
    join(g, 0, 0);
    g.last_joined = now;
    if (slot)
        *slot = g;
    else
        open_.push_back(g);
    return true;
}

void PencilTracer::DiscMerger::lay(const Group& g, Tally& tally) const {
    const PencilTracer& tr = tracer_;
    const double mx = g.x / g.w, my = g.y / g.w;
    const Frame frame(g.s, g.t, g.n);
    FootprintPair fp =
        principal_vectors(g.xx / g.w - mx * mx, g.xy / g.w - mx * my, g.yy / g.w - my * my, frame);
    FootprintPair disc;
    if (g.piece) {
        disc.a = g.sa / g.w;
        disc.b = g.sb / g.w;
        // The windows' mean direction (they differ by at most merge_window_change).
        double len = std::sqrt(g.swx * g.swx + g.swy * g.swy);
        disc.window_x = g.swx / len;
        disc.window_y = g.swy / len;
    } else {
        disc = principal_vectors(g.dxx / g.w, g.dxy / g.w, g.dyy / g.w, frame);
    }
    Hit h = g.hit;
    h.p = g.hit.p + g.s * mx + g.t * my;
    Walls walls = tr.walls_near(h, g.map, g.n, kernel_reach(fp, &disc), tally);
    Splat s = tr.make_splat(g.map, h, g.power, fp, walls, &disc);
    if (g.shadow) {
        // As make_deposits lays O: its read box marked in the Occluded sweep.
        if (tr.sweep_ == Sweep::Occluded && tr.reach_)
            tr.occluded_->splat(s, tr.options_.kernel, *tr.reach_);
        else
            tr.occluded_->splat(s, tr.options_.kernel);
        ++tally.counts.merged_shadow_discs;
        return;
    }
    tr.indirect_->splat(s, tr.options_.kernel);
    if (tr.caustic_part_) tr.caustic_part_->splat(s, tr.options_.kernel);
    ++tally.counts.merged_discs;
}

void PencilTracer::DiscMerger::flush(Tally& tally) {
    for (const Group& g : open_) lay(g, tally);
    open_.clear();
}

}  // namespace penumbra
