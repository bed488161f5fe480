// The pinhole camera: image right is forward x up, image up is `up`, row 0 at the top.
#pragma once

#include "core/math.h"
#include "scene/scene.h"

namespace penumbra {

class PinholeCamera {
  public:
    explicit PinholeCamera(const Camera& c)
        : origin_(c.position), width_(c.width), height_(c.height) {
        forward_ = normalize(c.look_at - c.position);
        right_ = normalize(cross(forward_, c.up));
        up_ = cross(right_, forward_);
        tan_half_ = std::tan(0.5 * c.fov_degrees * kPi / 180);
        aspect_ = double(c.width) / double(c.height);
    }
    // Ray through film position (px, py) in pixels, (0, 0) the top-left corner.
    Ray ray(double px, double py) const {
        double sx = (2 * px / width_ - 1) * tan_half_ * aspect_;
        double sy = (1 - 2 * py / height_) * tan_half_;
        return {origin_, normalize(forward_ + right_ * sx + up_ * sy), INFINITY};
    }
    // Film position of a world point (nothing useful behind the camera: returns false).
    bool project(Vec3 p, double& px, double& py) const {
        Vec3 d = p - origin_;
        double z = dot(d, forward_);
        if (z <= 0) return false;
        double sx = dot(d, right_) / (z * tan_half_ * aspect_);
        double sy = dot(d, up_) / (z * tan_half_);
        px = 0.5 * (sx + 1) * width_;
        py = 0.5 * (1 - sy) * height_;
        return true;
    }
    Vec3 origin() const { return origin_; }
    Vec3 forward() const { return forward_; }
    // Angular size of one pixel at the image centre (radians).
    double pixel_angle() const { return 2 * tan_half_ / height_; }
    int width() const { return width_; }
    int height() const { return height_; }

  private:
    Vec3 origin_, forward_, right_, up_;
    double tan_half_, aspect_;
    int width_, height_;
};

}  // namespace penumbra
