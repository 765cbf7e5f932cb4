#include "sdf/deep_sdf.h"

#include <algorithm>
#include <sstream>

#include <fmt/format.h>

#include "core/error.h"
#include "io/hdf5.h"

namespace surfsup::sdf {

void DeepSdfFamily::check() const {
  net.check();
  if (Wz.rows() != net.width()) fail("DeepSDF family: Wz has {} rows, the network is {} wide", Wz.rows(), net.width());
  if (Wz.cols() < 1) fail("DeepSDF family: the code has no entries");
  if (codes.rows() > 0 && codes.cols() != Wz.cols())
    fail("DeepSDF family: codes have {} entries, Wz expects {}", codes.cols(), Wz.cols());
  if (static_cast<Eigen::Index>(names.size()) != codes.rows())
    fail("DeepSDF family: {} names for {} codes", names.size(), codes.rows());
  if (!Wz.allFinite() || !codes.allFinite()) fail("DeepSDF family: non-finite values in Wz or the codes");
  if (!(code_sigma >= 0)) fail("DeepSDF family: code_sigma {} must be >= 0", code_sigma);
}

SirenNetwork DeepSdfFamily::decode(const Eigen::VectorXd& z) const {
  if (z.size() != Wz.cols()) fail("DeepSDF family {}: a code of {} entries, the family's have {}", family, z.size(), Wz.cols());
  if (!z.allFinite()) fail("DeepSDF family {}: the code has non-finite entries", family);
  SirenNetwork out = net;
  out.b[0] += Wz * z;
  out.source = fmt::format("{} (DeepSDF family, a decoded code)", family);
  out.solid = Aabb{};  // the decoded shape's box is not known in advance: the network's box
  return out;
}

Eigen::VectorXd DeepSdfFamily::code_of(const std::string& name) const {
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) {
    std::string some;
    for (std::size_t i = 0; i < std::min<std::size_t>(names.size(), 5); ++i) some += (i ? ", " : "") + names[i];
    fail("DeepSDF family {}: no training shape '{}' ({} shapes: {}{})", family, name, names.size(), some,
         names.size() > 5 ? ", ..." : "");
  }
  return codes.row(it - names.begin()).transpose();
}

std::vector<std::pair<int, double>> DeepSdfFamily::nearest(const Eigen::VectorXd& z, int k) const {
  std::vector<std::pair<int, double>> d;
  for (Eigen::Index i = 0; i < codes.rows(); ++i) d.emplace_back(static_cast<int>(i), (codes.row(i).transpose() - z).norm());
  std::sort(d.begin(), d.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  d.resize(std::min<std::size_t>(d.size(), static_cast<std::size_t>(std::max(k, 0))));
  return d;
}

void DeepSdfFamily::save(const std::filesystem::path& path) const {
  io::H5File f = io::H5File::create(path, kSchema, kSchemaVersion);
  write_to(f);
  f.commit();
}

void DeepSdfFamily::write_to(io::H5File& f) const {
  check();
  NeuralSdf(net).write_to(f);
  f.set_attr("family", family);
  f.set_attr("code_dim", code_dim());
  f.set_attr("code_sigma", code_sigma);
  f.write("Wz", Wz);
  f.write("codes", codes);
  std::string joined;
  for (const std::string& n : names) joined += n + "\n";
  f.write_string("names", joined);
}

DeepSdfFamily DeepSdfFamily::load(const std::filesystem::path& path) {
  const io::H5File f = io::H5File::open(path, kSchema, kSchemaVersion);
  try {
    DeepSdfFamily d;
    d.net = NeuralSdf::read_from(f);
    d.family = f.get_attr<std::string>("family");
    d.code_sigma = f.get_attr<double>("code_sigma");
    d.Wz = f.read<Eigen::MatrixXd>("Wz");
    d.codes = f.read<Eigen::MatrixXd>("codes");
    std::istringstream in(f.read_string("names"));
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) d.names.push_back(line);
    if (f.get_attr<int>("code_dim") != d.code_dim())
      fail("attribute code_dim {} but Wz has {} columns", f.get_attr<int>("code_dim"), d.code_dim());
    d.check();
    return d;
  } catch (const std::exception& e) {
    rethrow_with_context(f.where(), e);
  }
}

}  // namespace surfsup::sdf
