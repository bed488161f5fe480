// Image error over the pixels that do not see a luminaire anywhere in their footprint, for
// comparing renders of scenes whose luminaires are in view: a luminaire's edge is
// anti-aliased by a handful of eye samples in the two-pass render and by a thousand paths in
// a reference, a difference that says nothing about the transport.
#pragma once

#include "core/image_metrics.h"
#include "geometry/camera.h"
#include "geometry/traceable_scene.h"

namespace penumbra::testing {

inline ImageError compare_off_luminaire(const Scene& s, const Image& a, const Image& b) {
    TraceableScene ts(s);
    PinholeCamera cam(s.camera);
    Image ma = a, mb = b;
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x)
            for (double dy : {0.0, 0.5, 1.0})
                for (double dx : {0.0, 0.5, 1.0})
                    if (ts.intersect(cam.ray(x + dx, y + dy)).hit_luminaire())
                        ma.at(x, y) = mb.at(x, y) = Vec3(0.0);
    return compare_images(ma, mb);
}

}  // namespace penumbra::testing
