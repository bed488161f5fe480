// The bidirectional path tracer (--method bdpt): Veach's BDPT (thesis, chapter 10). Each
// sample traces a camera subpath and a light subpath and joins every prefix of one to every
// prefix of the other; the strategies (s light vertices, t camera vertices) are combined by
// multiple importance sampling with the power heuristic. The t = 1 strategies (light tracing)
// land on some other pixel and come back as splats. It converges where the path tracer cannot:
// light that reaches a diffuse surface from a small luminaire through mirrors and glass.
//
// Conventions (as the path tracer's): luminaires are opaque spheres that emit uniformly and
// absorb what reaches them; diffuse surfaces reflect on both sides; mirror and glass are
// delta BSDFs: never connected, and in MIS they pick their one direction with density 1 per
// unit solid angle (the delta cancels between strategies; the geometry term does not).
// Camera subpaths carry radiance, light subpaths importance: refraction scales radiance by
// eta^2 (eta = n_incident / n_transmitted along the camera path) and importance not at all.
#pragma once

#include <vector>

#include "core/rng.h"
#include "core/stats.h"
#include "geometry/camera.h"
#include "geometry/traceable_scene.h"

namespace penumbra {

// Which strategies contribute. The partial sets exist for tests: each is unbiased on its own
// (MIS over the set), so each must agree with All on paths it can sample.
enum class BdptStrategies {
    All,
    CameraOnly,  // t >= 2, s <= 1: the path tracer's strategies (BSDF sampling and NEE)
    LightOnly,   // t = 1: light tracing
};

struct BdptSettings {
    int max_depth = 8;       // scattering events per path, as the path tracer counts them
    int roulette_depth = 3;  // Russian roulette on each subpath after this many events
    BdptStrategies strategies = BdptStrategies::All;
};

// Light a sample sends to film position pixel (x, y): a t = 1 connection.
struct CameraSplat {
    int x, y;
    Rgb value;
};

namespace bdpt {

enum class VertexKind { Camera, Light, Surface };

// One vertex of a subpath. pdf_fwd is the density (per unit area at this vertex) with which
// its own subpath reached it; pdf_rev the density with which a subpath from the other end
// would reach it from the next vertex.
struct Vertex {
    VertexKind kind = VertexKind::Surface;
    Hit hit;  // p, ng (outward for a luminaire, the surface's own for others)
    const Material* material = nullptr;
    int luminaire = -1;
    bool delta = false;
    Rgb beta{1.0};  // throughput up to this vertex (light subpaths: including emission)
    double pdf_fwd = 0, pdf_rev = 0;
    Vec3 p() const { return hit.p; }
};

// The scene as the tracer sees it: camera importance, luminaire choice, emitted radiance.
class Context {
  public:
    Context(const TraceableScene& scene, const Camera& camera);
    const TraceableScene& scene;
    PinholeCamera camera;
    double film_area;  // of the film at unit distance from the pinhole

    // Solid-angle density of the camera's primary direction w (uniform over the film).
    double camera_pdf(Vec3 w) const;
    // Luminaire chosen by emitted power for a light subpath or an s = 1 connection.
    int choose_luminaire(double u) const;
    double luminaire_probability(int l) const { return probability_[size_t(l)]; }
    Rgb radiance(int l) const { return radiance_[size_t(l)]; }

  private:
    std::vector<double> cdf_, probability_;
    std::vector<Rgb> radiance_;
};

Vertex camera_vertex(const Context& c);
// A vertex on luminaire `l` at point p (outward normal n), with pdf_fwd its origin density
// (choice of luminaire times the area density of emission sampling).
Vertex light_vertex(const Context& c, int l, Vec3 p, Vec3 n, Rgb beta);
Vertex surface_vertex(const Context& c, const Hit& hit, Rgb beta);

// Appends `v` to the subpath, filling in v.pdf_fwd and the previous vertex's pdf_rev from
// where the subpath came from. The random walk and the tests build subpaths only this way.
void extend(const Context& c, std::vector<Vertex>& path, Vertex v);

// The MIS weight of strategy (s, t) for the path made of light[0..s) followed by
// eye[t-1..0] (light[0] is on a luminaire; for s = 0, eye[t-1] is). Recomputes the densities
// the connection changes. Power heuristic over the feasible strategies of `set`.
double mis_weight(const Context& c, const Vertex* light, int s, const Vertex* eye, int t,
                  BdptStrategies set);

}  // namespace bdpt

// One sample through film position (px, py): returns what lands on that pixel and appends the
// light-tracing contributions (this one sample's, not yet divided by anything) to `splats`.
Rgb bdpt_sample(const bdpt::Context& c, double px, double py, Rng& rng, const BdptSettings& s,
                RayCounts& counts, std::vector<CameraSplat>& splats);

}  // namespace penumbra
