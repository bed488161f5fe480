// Test fixtures for the illumination maps: one surface of every kind, built by hand (the maps
// do not depend on geometry/shapes), and samplers that place points uniformly by area
// independently of the maps' own parameterisations.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/rng.h"
#include "geometry/surface.h"
#include "maps/illumination_map.h"

namespace penumbra::maps_test {

inline Surface make_quad() {
    Surface s;
    s.kind = SurfaceKind::Polygon;
    s.name = "quad";
    // A 2 x 1 rectangle, tilted so that nothing lines up with the world axes.
    Vec3 o(0.3, -0.2, 0.1);
    Vec3 u = normalize(Vec3(1, 0.3, -0.2)) * 2.0;
    Vec3 v = normalize(cross(Vec3(0.2, 1, 0.4), u)) * 1.0;
    s.polygon = {o, o + u, o + u + v, o + v};
    s.frame = Frame(normalize(cross(u, v)));
    s.area = 2.0;
    return s;
}

inline Surface make_triangle() {
    Surface s;
    s.kind = SurfaceKind::Polygon;
    s.name = "triangle";
    s.polygon = {Vec3(0, 0, 0), Vec3(1.5, 0.2, 0), Vec3(0.4, 1.1, 0.3)};
    Vec3 n = cross(s.polygon[1] - s.polygon[0], s.polygon[2] - s.polygon[0]);
    s.area = 0.5 * length(n);
    s.frame = Frame(normalize(n));
    return s;
}

inline Surface make_disc() {
    Surface s;
    s.kind = SurfaceKind::Disc;
    s.name = "disc";
    s.center = Vec3(0.5, 1, -0.3);
    s.radius = 0.8;
    s.frame = Frame(normalize(Vec3(0.2, 1, 0.1)));
    s.area = kPi * s.radius * s.radius;
    return s;
}

inline Surface make_band() {
    Surface s;
    s.kind = SurfaceKind::CylinderBand;
    s.name = "band";
    s.center = Vec3(0, 0, 0);
    s.radius = 0.5;
    s.height = 1.2;
    s.frame = Frame(normalize(Vec3(0.1, 1, 0)));
    s.area = 2 * kPi * s.radius * s.height;
    return s;
}

inline Surface make_sphere() {
    Surface s;
    s.kind = SurfaceKind::Sphere;
    s.name = "sphere";
    s.center = Vec3(1, 2, 3);
    s.radius = 0.7;
    s.area = 4 * kPi * s.radius * s.radius;
    s.closed = true;
    return s;
}

// A square pyramid: the base is two coplanar triangles (one chart), the four sides one chart
// each.
inline Surface make_mesh() {
    Surface s;
    s.kind = SurfaceKind::Mesh;
    s.name = "pyramid";
    s.mesh_vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 0, 1), Vec3(0, 0, 1),
                       Vec3(0.5, 0.8, 0.5)};
    s.mesh_triangles = {{0, 2, 1}, {0, 3, 2}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};
    s.area = 0;
    for (const auto& t : s.mesh_triangles)
        s.area +=
            0.5 * length(cross(s.mesh_vertices[size_t(t[1])] - s.mesh_vertices[size_t(t[0])],
                               s.mesh_vertices[size_t(t[2])] - s.mesh_vertices[size_t(t[0])]));
    s.closed = true;
    return s;
}

// A latitude-longitude sphere of `rows` rows and 2 rows columns (4 rows^2 - 4 rows triangles,
// the pole rows fans), wound counter-clockwise seen from outside.
inline void uv_sphere(Vec3 centre, double radius, int rows, std::vector<Vec3>* vertices,
                      std::vector<std::array<int, 3>>* triangles) {
    int cols = 2 * rows;
    vertices->clear();
    triangles->clear();
    vertices->push_back(centre + Vec3(0, radius, 0));
    for (int j = 1; j < rows; ++j) {
        double th = kPi * j / rows;
        for (int i = 0; i < cols; ++i) {
            double ph = 2 * kPi * i / cols;
            vertices->push_back(centre + Vec3(std::sin(th) * std::cos(ph), std::cos(th),
                                              std::sin(th) * std::sin(ph)) *
                                             radius);
        }
    }
    vertices->push_back(centre - Vec3(0, radius, 0));
    int south = int(vertices->size()) - 1;
    auto ring = [&](int j, int i) { return 1 + (j - 1) * cols + i % cols; };
    for (int i = 0; i < cols; ++i) triangles->push_back({0, ring(1, i + 1), ring(1, i)});
    for (int j = 1; j < rows - 1; ++j)
        for (int i = 0; i < cols; ++i) {
            int a = ring(j, i), b = ring(j, i + 1), c = ring(j + 1, i), d = ring(j + 1, i + 1);
            triangles->push_back({a, b, d});
            triangles->push_back({a, d, c});
        }
    for (int i = 0; i < cols; ++i)
        triangles->push_back({south, ring(rows - 1, i), ring(rows - 1, i + 1)});
}

inline Surface make_sphere_mesh(int rows) {
    Surface s;
    s.kind = SurfaceKind::Mesh;
    s.name = "ball";
    uv_sphere(Vec3(0.2, 0.4, -0.1), 0.6, rows, &s.mesh_vertices, &s.mesh_triangles);
    s.area = 0;
    for (const auto& t : s.mesh_triangles)
        s.area +=
            0.5 * length(cross(s.mesh_vertices[size_t(t[1])] - s.mesh_vertices[size_t(t[0])],
                               s.mesh_vertices[size_t(t[2])] - s.mesh_vertices[size_t(t[0])]));
    s.closed = true;
    return s;
}

inline std::vector<Surface> all_surfaces() {
    return {make_quad(), make_triangle(), make_disc(), make_band(), make_sphere(), make_mesh()};
}

// A map set with R = 2^log2 on every surface (view-dependent mode with the exponent pinned).
inline IlluminationMaps build_maps(const std::vector<Surface>& surfaces, int log2) {
    IlluminationMaps maps;
    MapSettings settings;
    settings.min_log2 = settings.max_log2 = log2;
    maps.build(surfaces, std::vector<bool>(surfaces.size(), true), Camera{}, settings);
    return maps;
}

// Points evenly spread by area (about n^2 per triangle or surface), each with the area it
// stands for, laid out without reference to the maps' parameterisations (so that the maps'
// area accounting is what gets tested).
struct AreaSample {
    Vec3 p;
    int prim = 0;
    double area = 0;
};

// A Gaussian splat of `power` at sample `at` of surface `surface` (mapped by `m`), its
// sigmas `s1` and `s2` (world units) along the map's two tangent axes there.
inline Splat tangent_splat(const SurfaceMap& m, int surface, const AreaSample& at, Vec3 power,
                           double s1, double s2) {
    TangentFrame f = tangent_frame(m, at.p, to_map(m, at.p, at.prim));
    Splat sp;
    sp.surface = surface;
    sp.prim = at.prim;
    sp.p = at.p;
    sp.power = power;
    sp.a = f.e1 * s1;
    sp.b = f.e2 * s2;
    return sp;
}

inline void triangle_samples(Vec3 a, Vec3 b, Vec3 c, int prim, int n,
                             std::vector<AreaSample>* out) {
    double area = 0.5 * length(cross(b - a, c - a));
    // A midpoint lattice on the parallelogram a, b, c, folded into the triangle: a regular
    // lattice along the triangle's own edges, unrelated to the texel grid.
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            double u = (i + 0.5) / n, v = (j + 0.5) / n;
            if (u + v > 1) {
                u = 1 - u;
                v = 1 - v;
            }
            out->push_back({a + (b - a) * u + (c - a) * v, prim, area / (double(n) * n)});
        }
}

inline std::vector<AreaSample> area_samples(const Surface& s, int n) {
    std::vector<AreaSample> out;
    switch (s.kind) {
        case SurfaceKind::Polygon:
            for (size_t k = 1; k + 1 < s.polygon.size(); ++k)
                triangle_samples(s.polygon[0], s.polygon[k], s.polygon[k + 1], 0, n, &out);
            break;
        case SurfaceKind::Mesh:
            for (size_t t = 0; t < s.mesh_triangles.size(); ++t) {
                const auto& tri = s.mesh_triangles[t];
                triangle_samples(s.mesh_vertices[size_t(tri[0])], s.mesh_vertices[size_t(tri[1])],
                                 s.mesh_vertices[size_t(tri[2])], int(t), n, &out);
            }
            break;
        case SurfaceKind::Disc: {
            // Vogel's sunflower spiral: even spacing, no clustering at the centre.
            int count = n * n;
            for (int k = 0; k < count; ++k) {
                double r = s.radius * std::sqrt((k + 0.5) / count);
                double phi = k * kPi * (3 - std::sqrt(5.0));
                Vec3 p = s.center + (s.frame.s * std::cos(phi) + s.frame.t * std::sin(phi)) * r;
                out.push_back({p, 0, s.area / count});
            }
            break;
        }
        case SurfaceKind::CylinderBand:
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    double phi = 2 * kPi * (i + 0.5) / n, h = s.height * (j + 0.5) / n;
                    Vec3 p = s.center +
                             (s.frame.s * std::cos(phi) + s.frame.t * std::sin(phi)) * s.radius +
                             s.frame.n * h;
                    out.push_back({p, 0, s.area / (double(n) * n)});
                }
            break;
        case SurfaceKind::Sphere: {
            // Spherical Fibonacci lattice: even spacing, no clustering at the poles.
            int count = 2 * n * n;
            for (int k = 0; k < count; ++k) {
                double z = 1 - 2 * (k + 0.5) / count, phi = k * kPi * (3 - std::sqrt(5.0));
                double rho = std::sqrt(std::max(0.0, 1 - z * z));
                Vec3 d(rho * std::cos(phi), rho * std::sin(phi), z);
                out.push_back({s.center + d * s.radius, 0, s.area / count});
            }
            break;
        }
    }
    return out;
}

// Random points on the surface (uniform by area), with points hugging the borders mixed in.
inline std::vector<AreaSample> random_points(const Surface& s, int count, uint64_t seed) {
    Rng rng(seed);
    std::vector<AreaSample> out;
    auto tri = [&](Vec3 a, Vec3 b, Vec3 c, int prim, bool edge) {
        double u = rng.uniform(), v = rng.uniform();
        if (u + v > 1) {
            u = 1 - u;
            v = 1 - v;
        }
        if (edge) v = 1e-7;  // on edge a-b, just inside
        out.push_back({a + (b - a) * u + (c - a) * v, prim, 0});
    };
    for (int k = 0; k < count; ++k) {
        bool edge = k % 4 == 0;
        switch (s.kind) {
            case SurfaceKind::Polygon: {
                size_t f = 1 + size_t(rng.uniform() * double(s.polygon.size() - 2));
                if (edge) {
                    // A point just inside a random edge.
                    size_t e = size_t(rng.uniform() * double(s.polygon.size()));
                    Vec3 a = s.polygon[e], b = s.polygon[(e + 1) % s.polygon.size()];
                    Vec3 c(0.0);
                    for (Vec3 q : s.polygon) c += q / double(s.polygon.size());
                    Vec3 p = a + (b - a) * rng.uniform();
                    out.push_back({p + (c - p) * 1e-7, 0, 0});
                } else {
                    tri(s.polygon[0], s.polygon[f], s.polygon[f + 1], 0, false);
                }
                break;
            }
            case SurfaceKind::Mesh: {
                size_t t = size_t(rng.uniform() * double(s.mesh_triangles.size()));
                const auto& m = s.mesh_triangles[t];
                tri(s.mesh_vertices[size_t(m[0])], s.mesh_vertices[size_t(m[1])],
                    s.mesh_vertices[size_t(m[2])], int(t), edge);
                break;
            }
            case SurfaceKind::Disc: {
                double r = edge ? s.radius * (1 - 1e-7) : s.radius * std::sqrt(rng.uniform());
                double phi = 2 * kPi * rng.uniform();
                out.push_back(
                    {s.center + (s.frame.s * std::cos(phi) + s.frame.t * std::sin(phi)) * r, 0, 0});
                break;
            }
            case SurfaceKind::CylinderBand: {
                double phi = edge && k % 8 == 0
                                 ? 1e-9 * (rng.uniform() - 0.5) + 2 * kPi * (k % 16 == 0)
                                 : 2 * kPi * rng.uniform();
                double h =
                    edge ? (k % 8 == 4 ? 1e-7 : s.height * (1 - 1e-7)) : s.height * rng.uniform();
                out.push_back(
                    {s.center + (s.frame.s * std::cos(phi) + s.frame.t * std::sin(phi)) * s.radius +
                         s.frame.n * h,
                     0, 0});
                break;
            }
            case SurfaceKind::Sphere: {
                double z = 1 - 2 * rng.uniform(), phi = 2 * kPi * rng.uniform();
                double rho = std::sqrt(std::max(0.0, 1 - z * z));
                Vec3 d(rho * std::cos(phi), rho * std::sin(phi), z);
                if (edge) {
                    // On a cube edge or corner of the map.
                    d = Vec3(1, (k % 8 == 0) ? 1 : 2 * rng.uniform() - 1, 1);
                    d = normalize(d);
                }
                out.push_back({s.center + d * s.radius, 0, 0});
                break;
            }
        }
    }
    return out;
}

}  // namespace penumbra::maps_test
