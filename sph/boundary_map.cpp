#include "sph/boundary_map.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <mutex>

#include <fmt/format.h>

#include "core/error.h"
#include "sdf/surface_toml.h"

namespace surfsup::sph {

std::string boundary_map_key(const char* model, const sdf::Sdf& surface, const sdf::Aabb& domain, const std::vector<double>& numbers) {
  try {
    std::string key = fmt::format("{}|{}|{} {} {}|{} {} {}", model, sdf::surface_to_toml(surface), domain.lo.x(), domain.lo.y(),
                                  domain.lo.z(), domain.hi.x(), domain.hi.y(), domain.hi.z());
    for (double v : numbers) key += fmt::format("|{}", v);
    return key;
  } catch (const Error&) {
    return "";
  }
}

std::shared_ptr<const BoundaryMap> cached_boundary_map(const std::string& key,
                                                       const std::function<std::shared_ptr<const BoundaryMap>()>& build) {
  if (key.empty()) return build();
  struct Entry {
    std::shared_ptr<const BoundaryMap> map;
    std::uint64_t used = 0;  // tick of the last lookup
  };
  static std::mutex mutex;
  static std::map<std::string, Entry> cache;
  static std::uint64_t tick = 0;
  constexpr std::size_t kCapacity = 16;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (auto it = cache.find(key); it != cache.end()) {
      it->second.used = ++tick;
      return it->second.map;
    }
  }
  auto map = build();
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = cache.find(key); it != cache.end()) return it->second.map;  // built meanwhile by another thread
  // Least recently used out.
  if (cache.size() >= kCapacity)
    cache.erase(std::min_element(cache.begin(), cache.end(), [](const auto& a, const auto& b) { return a.second.used < b.second.used; }));
  return cache.emplace(key, Entry{map, ++tick}).first->second.map;
}

}  // namespace surfsup::sph
