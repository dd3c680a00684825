#pragma once
// Pinhole cameras with Brown-Conrady distortion (OpenCV's k1 k2 p1 p2 k3), and
// the depth-plus-colour pair of an RGB-D sensor.

#include <array>
#include <optional>

#include "pipeline/core/vec3.h"

namespace lenslet {

struct PixelCoord {
  double u = 0, v = 0;  // pixel units; (0, 0) is the centre of the top-left pixel
};

struct Intrinsics {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 5> distortion{};  // k1 k2 p1 p2 k3

  bool hasDistortion() const;

  // Camera-frame point (z > 0) to pixel, with distortion. nullopt if z <= 0.
  std::optional<PixelCoord> project(const Vec3& point) const;

  // Pixel to the undistorted normalised ray (x/z, y/z, 1). Distortion is
  // inverted by fixed-point iteration, exact to well under 1e-6 for the
  // distortions of real depth cameras.
  Vec3 unprojectRay(const PixelCoord& pixel) const;

  // Normalised undistorted coordinates to distorted normalised coordinates.
  void distortNormalized(double x, double y, double& xd, double& yd) const;

  // Same intrinsics for an image resized by (sx, sy).
  Intrinsics scaled(double sx, double sy) const;
};

struct CameraModel {
  Intrinsics depth;
  Intrinsics color;
  // Depth-camera frame to colour-camera frame: Xc = rotation * Xd + translation_mm.
  Mat3 rotation = Mat3::identity();
  Vec3 translation_mm{};

  // Depth-camera-frame point to colour pixel (extrinsics, intrinsics, distortion).
  std::optional<PixelCoord> colorPixelOf(const Vec3& depth_point_mm) const;

  // True when the colour image is registered to depth pixel for pixel (same
  // intrinsics, identity extrinsics), as for pre-registered datasets.
  bool colorRegisteredToDepth() const;
};

}  // namespace lenslet
