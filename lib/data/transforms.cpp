#include "data/transforms.h"

// libjpeg's header needs <cstdio> (FILE) before it.
#include <jpeglib.h>

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/io.h"

namespace mvpose::data {

geometry::Camera crop_camera(const geometry::Camera& source, const Box& box, double scale, int size,
                             double rotation) {
  if (box.empty()) throw Error("crop_camera: empty box for camera '" + source.name + "'");
  const Eigen::Vector2d centre(0.5 * (box.left + box.right), 0.5 * (box.top + box.bottom));
  const double side = std::max(box.right - box.left, box.bottom - box.top) * scale;
  const Eigen::Matrix2Xd undistorted = source.undistort_pixels(centre);
  // A focal length scaled by size / side shows `side` source pixels (near the centre) as `size`
  // crop pixels: the resize is part of the same warp.
  const double focal = 0.5 * (source.K(0, 0) + source.K(1, 1)) * size / side;
  geometry::Camera crop = source.repointed_at(undistorted.col(0), size, size, focal);
  if (rotation != 0.0) crop = crop.rotated_about_optical_axis(rotation);
  return crop;
}

Box projected_box(const geometry::Camera& camera, const Eigen::Matrix3Xd& joints_3d) {
  const Eigen::Matrix2Xd pixels = camera.project(joints_3d, true);
  if (pixels.cols() == 0 || !pixels.allFinite()) return {};
  const Eigen::Vector2d lo = pixels.rowwise().minCoeff(), hi = pixels.rowwise().maxCoeff();
  return {lo.y(), lo.x(), hi.y(), hi.x()};
}

Box grown_box(const Box& box, double margin, const geometry::Camera& camera) {
  if (!(box.bottom >= box.top && box.right >= box.left)) return {};
  const double m = margin * std::max(box.bottom - box.top, box.right - box.left);
  const Box out{std::max(0.0, box.top - m), std::max(0.0, box.left - m),
                std::min(camera.height - 1.0, box.bottom + m),
                std::min(camera.width - 1.0, box.right + m)};
  if (out.bottom - out.top < 2.0 || out.right - out.left < 2.0) return {};
  return out;
}

Box box_around(const geometry::Camera& camera, const Eigen::Matrix3Xd& points, double margin) {
  Eigen::Matrix3Xd visible(3, points.cols());
  Eigen::Index n = 0;
  for (Eigen::Index j = 0; j < points.cols(); ++j)
    if (points.col(j).allFinite() && camera.cam_from_world(points.col(j)).z() > 0.0)
      visible.col(n++) = points.col(j);
  if (n == 0) return {};
  return grown_box(projected_box(camera, visible.leftCols(n)), margin, camera);
}

cv::Mat warp_image(const cv::Mat& image, const geometry::Camera& source,
                   const geometry::Camera& target) {
  std::vector<float> map_x, map_y;
  target.warp_from(source, &map_x, &map_y);
  const cv::Mat mx(target.height, target.width, CV_32F, map_x.data());
  const cv::Mat my(target.height, target.width, CV_32F, map_y.data());
  cv::Mat out;
  cv::remap(image, out, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  return out;
}

namespace {

// libjpeg's error manager, made strict: an error jumps back to decode_jpeg, and the first warning
// (libjpeg's "Corrupt JPEG data: ...", which it otherwise prints to stderr naming no file and
// then decodes on) is kept so that the image is refused.
struct StrictJpegErrors {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {};
  bool warned = false;
};

[[noreturn]] void jpeg_error_exit(j_common_ptr info) {
  auto* errors = reinterpret_cast<StrictJpegErrors*>(info->err);
  (*info->err->format_message)(info, errors->message);
  std::longjmp(errors->jump, 1);
}

// A warning (corrupt data, premature end) ends the decoding at once: decoding on would fill the
// rest of the image with guesses, which for a header promising gigapixels takes minutes.
[[noreturn]] void jpeg_warning_exit(j_common_ptr info) {
  auto* errors = reinterpret_cast<StrictJpegErrors*>(info->err);
  (*info->err->format_message)(info, errors->message);
  errors->warned = true;
  std::longjmp(errors->jump, 1);
}

void jpeg_emit_message(j_common_ptr info, int level) {
  if (level < 0) jpeg_warning_exit(info);  // level >= 0: trace messages
}

// The largest image decoded (pixels): beyond every camera, and a corrupt header's size must not
// become an allocation of gigabytes.
constexpr uint64_t kMaxJpegPixels = uint64_t{1} << 27;

// Decodes a JPEG as 8-bit BGR, as cv::imdecode does (the same libjpeg, its default settings, no
// EXIF rotation: calibration refers to the sensor's pixel grid). Returns an empty Mat for colour
// spaces it leaves to OpenCV (CMYK, YCCK). No C++ object with a destructor lives between setjmp
// and a longjmp back to it.
cv::Mat decode_jpeg(const std::string& bytes, const std::string& path) {
  jpeg_decompress_struct info;
  StrictJpegErrors errors;
  cv::Mat image;
  info.err = jpeg_std_error(&errors.manager);
  errors.manager.error_exit = jpeg_error_exit;
  errors.manager.emit_message = jpeg_emit_message;
  if (setjmp(errors.jump)) {
    jpeg_destroy_decompress(&info);
    throw Error(path + (errors.warned ? ": corrupt JPEG data (" : ": corrupt JPEG (") +
                errors.message + "); re-extract this frame");
  }
  jpeg_create_decompress(&info);
  jpeg_mem_src(&info, reinterpret_cast<const unsigned char*>(bytes.data()),
               static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&info, TRUE);
  if (info.jpeg_color_space == JCS_CMYK || info.jpeg_color_space == JCS_YCCK) {
    jpeg_destroy_decompress(&info);
    return image;
  }
  if (uint64_t{info.image_width} * info.image_height > kMaxJpegPixels) {
    const std::string size =
        std::to_string(info.image_width) + "x" + std::to_string(info.image_height);
    jpeg_destroy_decompress(&info);
    throw Error(path + ": a JPEG of " + size + " pixels, more than the " +
                std::to_string(kMaxJpegPixels) + " mvpose decodes (a corrupt header?)");
  }
  info.out_color_space = JCS_EXT_BGR;
  jpeg_start_decompress(&info);
  image.create(static_cast<int>(info.output_height), static_cast<int>(info.output_width), CV_8UC3);
  while (info.output_scanline < info.output_height) {
    JSAMPROW row = image.ptr(static_cast<int>(info.output_scanline));
    jpeg_read_scanlines(&info, &row, 1);
  }
  jpeg_finish_decompress(&info);
  jpeg_destroy_decompress(&info);
  return image;
}

}  // namespace

cv::Mat read_image(const std::string& path) {
  std::string bytes = core::read_file(path, "image");
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(bytes[i]); };
  // A JPEG ends with the EOI marker FF D9 (possibly followed by padding); OpenCV decodes a
  // truncated one into a partly grey image without reporting it.
  const bool jpeg = bytes.size() >= 2 && byte(0) == 0xFF && byte(1) == 0xD8;
  cv::Mat image;
  if (jpeg) {
    size_t end = bytes.size();
    while (end > 2 && byte(end - 1) == 0x00) --end;
    if (end < 4 || byte(end - 2) != 0xFF || byte(end - 1) != 0xD9)
      throw Error(path + ": truncated JPEG (no end-of-image marker); re-extract this frame");
    // A file cut short and given an end marker again still decodes with libjpeg's warnings:
    // decode_jpeg refuses it.
    image = decode_jpeg(bytes, path);
  }
  if (image.empty() && !bytes.empty())
    image = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data()),
                         cv::IMREAD_COLOR);
  if (image.empty()) throw Error(path + ": not a decodable image (corrupt or empty file)");
  return image;
}

void color_jitter(cv::Mat* rgb, double strength, core::Random* random) {
  if (strength <= 0.0) return;
  const double brightness = random->uniform(1.0 - strength, 1.0 + strength);
  const double contrast = random->uniform(1.0 - strength, 1.0 + strength);
  const double saturation = random->uniform(1.0 - strength, 1.0 + strength);
  *rgb *= brightness;
  cv::Mat gray;
  cv::cvtColor(*rgb, gray, cv::COLOR_RGB2GRAY);
  const double mean_gray = cv::mean(gray)[0];
  // Contrast blends with the mean grey level, saturation with the pixel's own grey level.
  *rgb = *rgb * contrast + cv::Scalar::all((1.0 - contrast) * mean_gray);
  cv::cvtColor(*rgb, gray, cv::COLOR_RGB2GRAY);
  cv::Mat gray3;
  cv::cvtColor(gray, gray3, cv::COLOR_GRAY2RGB);
  cv::addWeighted(*rgb, saturation, gray3, 1.0 - saturation, 0.0, *rgb);
  *rgb = cv::max(*rgb, 0.0);
  *rgb = cv::min(*rgb, 1.0);
}

cv::Mat to_rgb_float(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb, CV_32FC3, 1.0 / 255.0);
  return rgb;
}

torch::Tensor to_normalised_tensor(const cv::Mat& rgb, const std::array<double, 3>& mean,
                                   const std::array<double, 3>& std) {
  cv::Mat contiguous = rgb.isContinuous() ? rgb : rgb.clone();
  torch::Tensor hwc = torch::from_blob(contiguous.data, {rgb.rows, rgb.cols, 3}, torch::kFloat32);
  torch::Tensor chw = hwc.permute({2, 0, 1}).clone();
  const auto m = torch::tensor({mean[0], mean[1], mean[2]}, torch::kFloat32).view({3, 1, 1});
  const auto s = torch::tensor({std[0], std[1], std[2]}, torch::kFloat32).view({3, 1, 1});
  return (chw - m) / s;
}

cv::Mat to_bgr_image(const torch::Tensor& image, const std::array<double, 3>& mean,
                     const std::array<double, 3>& std) {
  const auto m = torch::tensor({mean[0], mean[1], mean[2]}, torch::kFloat32).view({3, 1, 1});
  const auto s = torch::tensor({std[0], std[1], std[2]}, torch::kFloat32).view({3, 1, 1});
  torch::Tensor rgb = (image.detach().to(torch::kCPU, torch::kFloat32) * s + m)
                          .clamp(0, 1)
                          .mul(255)
                          .round()
                          .to(torch::kUInt8)
                          .permute({1, 2, 0})
                          .contiguous();
  cv::Mat wrapped(static_cast<int>(rgb.size(0)), static_cast<int>(rgb.size(1)), CV_8UC3,
                  rgb.data_ptr());
  cv::Mat bgr;
  cv::cvtColor(wrapped, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace mvpose::data
