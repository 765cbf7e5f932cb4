#include "io/png.h"

#include <algorithm>
#include <memory>
#include <new>
#include <string>

#include "core/atomic_path.h"
#include "core/error.h"

// The stb implementations, private to this file (static linkage: no clash with libstb).
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb/stb_image.h>

namespace surfsup::io {

namespace {

std::size_t pixel_count(int width, int height) {
  return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
}

}  // namespace

Image::Image(int width, int height, Rgb fill) : width(width), height(height) {
  if (width < 0 || height < 0) fail("image size {} x {}: expected width, height >= 0", width, height);
  rgb.resize(3 * pixel_count(width, height));
  for (std::size_t i = 0; i < rgb.size(); i += 3) std::copy(fill.begin(), fill.end(), rgb.begin() + i);
}

Rgb Image::at(int x, int y) const {
  if (x < 0 || x >= width || y < 0 || y >= height) fail("pixel ({}, {}) is outside the {} x {} image", x, y, width, height);
  const std::size_t i = 3 * (static_cast<std::size_t>(y) * width + x);
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

void Image::set(int x, int y, Rgb color) {
  if (x < 0 || x >= width || y < 0 || y >= height) fail("pixel ({}, {}) is outside the {} x {} image", x, y, width, height);
  const std::size_t i = 3 * (static_cast<std::size_t>(y) * width + x);
  std::copy(color.begin(), color.end(), rgb.begin() + i);
}

void write_png(const std::filesystem::path& path, const Image& image) {
  const std::string where = path.string();
  if (image.width <= 0 || image.height <= 0)
    fail("{}: cannot write an empty image ({} x {})", where, image.width, image.height);
  if (image.rgb.size() != 3 * pixel_count(image.width, image.height))
    fail("{}: image has {} bytes, expected 3 x {} x {}", where, image.rgb.size(), image.width, image.height);
  struct Sink {
    std::string bytes;
    bool out_of_memory = false;
  } sink;
  // No exception may cross stb's callback: a failed append is recorded instead.
  const int ok = stbi_write_png_to_func(
      [](void* context, void* data, int size) {
        auto* s = static_cast<Sink*>(context);
        try {
          s->bytes.append(static_cast<const char*>(data), static_cast<std::size_t>(size));
        } catch (const std::bad_alloc&) {
          s->out_of_memory = true;
        }
      },
      &sink, image.width, image.height, 3, image.rgb.data(), 3 * image.width);
  if (!ok || sink.out_of_memory) fail("{}: PNG encoding failed{}", where, sink.out_of_memory ? " (out of memory)" : "");
  write_file_atomic(path, sink.bytes);
}

Image read_png(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string bytes = read_file(path);
  int width = 0, height = 0, channels = 0;
  const std::unique_ptr<stbi_uc, void (*)(void*)> pixels(
      stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(bytes.data()), static_cast<int>(bytes.size()), &width,
                            &height, &channels, 3),
      stbi_image_free);
  if (!pixels) fail("{}: cannot decode PNG ({})", where, stbi_failure_reason());
  Image image;
  image.width = width;
  image.height = height;
  image.rgb.assign(pixels.get(), pixels.get() + 3 * pixel_count(width, height));
  return image;
}

}  // namespace surfsup::io
