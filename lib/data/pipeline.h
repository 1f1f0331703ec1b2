#pragma once

// data::Pipeline: RawSample -> Sample, the same for every dataset format. Per view: a square crop
// around the person's box, undistorted, seen by a virtual camera pointed at the crop centre,
// resized to the network input, optionally rolled about the optical axis (the paper's in-plane
// rotation augmentation, Sec. 4) and colour-jittered, then ImageNet-normalised. All geometric
// steps are one warp of the source image, and the sample carries the virtual cameras, so joints
// projected with `proj` land on the image content.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "data/sample.h"

namespace mvpose::data {

class ImageCache;

struct PipelineOptions {
  /// Crop side in pixels (square crops).
  int input_size = 256;
  /// Crop side = max(box width, box height) * crop_scale.
  double crop_scale = 1.0;
  /// Apply the augmentations below; training sets it, evaluation never does.
  bool augment = false;
  /// Maximum in-plane rotation in degrees (uniform in [-x, x]); the camera rolls with the crop.
  double rotation_deg = 30.0;
  /// Colour jitter strength (brightness, contrast, saturation factors in [1 - x, 1 + x]).
  double color_jitter = 0.3;
  /// Crop scale jitter: the crop side times a factor uniform in [1 - x, 1 + x] (0: off), so the
  /// model also sees people smaller or larger than the box makes them.
  double scale_jitter = 0.0;
  /// Crop shift: the crop centre moved by up to x times the crop side along each image axis
  /// (uniform; 0: off), so the model also sees people off the centre of the crop.
  double shift = 0.0;
  /// Per-channel RGB mean and std of the normalisation (ImageNet's).
  std::array<double, 3> mean{0.485, 0.456, 0.406};
  std::array<double, 3> std{0.229, 0.224, 0.225};

  /// input_size, crop_scale and the augment.* keys; `augment` itself is not a key: the command
  /// decides whether it trains.
  template <typename Binder>
  void bind(Binder& b) {
    b("input_size", input_size,
      "crop side in pixels, the model's input too (a multiple of 32; formerly model.input_size)");
    b("crop_scale", crop_scale, "crop side = max box side * crop_scale");
    b("augment.rotation_deg", rotation_deg,
      "training: in-plane rotation up to +-this many degrees (camera rolls with it)");
    b("augment.color_jitter", color_jitter,
      "training: brightness/contrast/saturation factors in [1-x, 1+x]");
    b("augment.scale", scale_jitter, "training: crop side times a factor in [1-x, 1+x] (0: off)");
    b("augment.shift", shift,
      "training: crop centre moved by up to x times the crop side on each axis (0: off)");
  }
  void check() const;
};

class Pipeline {
 public:
  explicit Pipeline(PipelineOptions options);

  /// Runs every transform on `raw`; `seed` fixes the augmentation. Throws mvpose::Error naming
  /// the image file for missing or corrupt images. Views marked invalid get a zero image (the
  /// normalised mean colour) and a crop camera pointed at the projected joints, so `proj` stays
  /// meaningful. Without `images` no image is read: every view's image is zero and the rest
  /// (cameras, labels, validity) is as with them.
  Sample process(const RawSample& raw, uint64_t seed, bool images = true) const;

  const PipelineOptions& options() const { return options_; }

  /// Reads the views' image files through `cache` (shared by copies of this pipeline; null: from
  /// the files every time). The samples are the same either way.
  void use_image_cache(std::shared_ptr<ImageCache> cache) { image_cache_ = std::move(cache); }
  const std::shared_ptr<ImageCache>& image_cache() const { return image_cache_; }

 private:
  PipelineOptions options_;
  std::shared_ptr<ImageCache> image_cache_;
};

}  // namespace mvpose::data
