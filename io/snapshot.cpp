#include "io/snapshot.hpp"

#include <hdf5.h>
#include <pwd.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <mutex>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "io/atomic_file.hpp"

#ifndef RESOS_VERSION_STRING
#define RESOS_VERSION_STRING "0.1.0"  // keep in step with project(VERSION) in CMakeLists.txt
#endif

namespace resos::io {

namespace {

// Paths inside the file; the XDMF sidecar and docs/outputs.md refer to the same names.
constexpr const char* kParticleGroup = "/particles/trajectory";
constexpr const char* kPositionValue = "/particles/trajectory/position/value";
constexpr const char* kRadius = "/particles/trajectory/radius";
constexpr const char* kActive = "/particles/trajectory/active";
constexpr const char* kFraction = "/particles/trajectory/fraction";
constexpr const char* kId = "/particles/trajectory/id";

// The HDF5 library is built without thread safety: one writer at a time.
std::mutex& hdf5_mutex() {
  static std::mutex mutex;
  return mutex;
}

// Silences HDF5's own printing of its error stack while we turn errors into exceptions.
class QuietHdf5Errors {
 public:
  QuietHdf5Errors() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5Errors() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5Errors(const QuietHdf5Errors&) = delete;
  QuietHdf5Errors& operator=(const QuietHdf5Errors&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// The innermost message of HDF5's error stack (e.g. "unable to open file: ... No such file").
std::string hdf5_error_detail() {
  std::string detail;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned, const H5E_error2_t* error, void* out) -> herr_t {
        auto& text = *static_cast<std::string*>(out);
        if (text.empty() && error->desc != nullptr) text = error->desc;
        return 0;
      },
      &detail);
  return detail;
}

// Errors raised while the HDF5 file is built carry what failed; write_snapshot adds the path.
struct Hdf5Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] void fail(const std::string& what) {
  const auto detail = hdf5_error_detail();
  throw Hdf5Failure(detail.empty() ? what : what + " (" + detail + ")");
}

void check(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
}

// Owns one HDF5 identifier (file, group, dataset, dataspace, datatype, property list).
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t), const std::string& what) : id_(id), close_(close) {
    if (id_ < 0) fail(what);
  }
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(Handle&& other) noexcept : id_(other.id_), close_(other.close_) { other.id_ = H5I_INVALID_HID; }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle& operator=(Handle&&) = delete;
  hid_t get() const { return id_; }
  // Closes now and reports failure (the destructor cannot).
  void close(const std::string& what) {
    const auto status = close_(id_);
    id_ = H5I_INVALID_HID;
    check(status, what);
  }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

Handle make_group(hid_t parent, const std::string& name) {
  return Handle(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                "cannot create group " + name);
}

Handle make_space(const std::vector<hsize_t>& dims, const std::vector<hsize_t>& maxdims = {}) {
  if (dims.empty()) return Handle(H5Screate(H5S_SCALAR), H5Sclose, "cannot create scalar dataspace");
  return Handle(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.empty() ? nullptr : maxdims.data()),
                H5Sclose, "cannot create dataspace");
}

// Variable-length UTF-8 strings: h5py (and so MDAnalysis) reads them as text (str), where
// fixed-length strings come back as bytes.
Handle string_type() {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create string type");
  check(H5Tset_size(type.get(), H5T_VARIABLE), "cannot make string type variable-length");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "cannot set string encoding");
  return type;
}

void write_string_attribute(hid_t object, const std::string& name, const std::vector<std::string>& values, bool scalar) {
  auto type = string_type();
  std::vector<const char*> pointers;
  for (const auto& v : values) pointers.push_back(v.c_str());
  auto space = scalar ? make_space({}) : make_space({values.size()});
  Handle attribute(H5Acreate2(object, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                   "cannot create attribute " + name);
  check(H5Awrite(attribute.get(), type.get(), pointers.data()), "cannot write attribute " + name);
}

void write_string_attribute(hid_t object, const std::string& name, const std::string& value) {
  write_string_attribute(object, name, std::vector<std::string>{value}, true);
}

void write_int_attribute(hid_t object, const std::string& name, const std::vector<std::int32_t>& values, bool scalar) {
  auto space = scalar ? make_space({}) : make_space({values.size()});
  Handle attribute(H5Acreate2(object, name.c_str(), H5T_STD_I32LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                   "cannot create attribute " + name);
  check(H5Awrite(attribute.get(), H5T_NATIVE_INT32, values.data()), "cannot write attribute " + name);
}

// A dataset of fixed shape (time-independent H5MD element, or a parameter).
void write_dataset(hid_t parent, const std::string& name, hid_t file_type, hid_t memory_type,
                   const std::vector<hsize_t>& dims, const void* data, const std::string& unit = {}) {
  auto space = make_space(dims);
  Handle dataset(H5Dcreate2(parent, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                 H5Dclose, "cannot create dataset " + name);
  check(H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "cannot write dataset " + name);
  if (!unit.empty()) write_string_attribute(dataset.get(), "unit", unit);
}

// An H5MD time-dependent element holding one frame: group `name` with step [1], time [1] and
// value [1][shape...], the first dimension extensible as the specification's [variable].
void write_time_series(hid_t parent, const std::string& name, const std::vector<hsize_t>& shape,
                       const double* value, const std::string& unit) {
  auto group = make_group(parent, name);
  auto extensible = [](std::vector<hsize_t> dims, const std::vector<hsize_t>& chunk, hid_t file_type,
                       hid_t memory_type, hid_t loc, const std::string& dataset_name, const void* data) {
    std::vector<hsize_t> maxdims = dims;
    maxdims[0] = H5S_UNLIMITED;
    auto space = make_space(dims, maxdims);
    Handle properties(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "cannot create dataset properties");
    check(H5Pset_chunk(properties.get(), static_cast<int>(chunk.size()), chunk.data()), "cannot set chunking of " + dataset_name);
    Handle dataset(H5Dcreate2(loc, dataset_name.c_str(), file_type, space.get(), H5P_DEFAULT, properties.get(), H5P_DEFAULT),
                   H5Dclose, "cannot create dataset " + dataset_name);
    check(H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "cannot write dataset " + dataset_name);
    return dataset;
  };
  const std::int64_t step = 0;
  const double time = 0.0;
  extensible({1}, {1}, H5T_STD_I64LE, H5T_NATIVE_INT64, group.get(), "step", &step);
  extensible({1}, {1}, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, group.get(), "time", &time);
  std::vector<hsize_t> dims{1};
  dims.insert(dims.end(), shape.begin(), shape.end());
  // Chunks of at most 2^16 particles (1.5 MiB of positions): large files stay readable in pieces.
  std::vector<hsize_t> chunk = dims;
  if (chunk.size() > 1) chunk[1] = std::min<hsize_t>(chunk[1], hsize_t{1} << 16);
  auto dataset = extensible(dims, chunk, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, group.get(), "value", value);
  if (!unit.empty()) write_string_attribute(dataset.get(), "unit", unit);
}

std::string author_name(const Snapshot& snapshot) {
  for (const auto& [key, value] : snapshot.text_parameters)
    if (key == "author" && !value.empty()) return value;
  if (const passwd* user = ::getpwuid(::getuid()); user != nullptr && user->pw_name != nullptr && *user->pw_name) return user->pw_name;
  if (const char* user = std::getenv("USER"); user != nullptr && *user) return user;
  return "unknown";
}

bool use_int64_ids(std::size_t n) { return n > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()); }

// /particles/trajectory: the box, the positions and the per-particle elements.
void write_particles(hid_t file, const Snapshot& s) {
  const std::size_t n = s.x.size();
  auto particles = make_group(file, "particles");
  auto trajectory = make_group(particles.get(), "trajectory");
  auto box = make_group(trajectory.get(), "box");
  write_int_attribute(box.get(), "dimension", {3}, true);
  write_string_attribute(box.get(), "boundary", {"periodic", "periodic", "periodic"}, false);
  const double edges[3] = {s.box_length, s.box_length, s.box_length};
  write_time_series(box.get(), "edges", {3}, edges, s.unit);

  std::vector<double> buffer(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    buffer[3 * i] = s.x[i];
    buffer[3 * i + 1] = s.y[i];
    buffer[3 * i + 2] = s.z[i];
  }
  // No `unit` on position/value: MDAnalysis refuses to open a file whose position unit it does
  // not know (mm, um); the length unit stays on box/edges/value and radius (docs/outputs.md).
  write_time_series(trajectory.get(), "position", {n, 3}, buffer.data(), {});

  buffer.resize(n);
  for (std::size_t i = 0; i < n; ++i) buffer[i] = 0.5 * s.diameter[i];  // radius = d/2
  write_dataset(trajectory.get(), "radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {n}, buffer.data(), s.unit);

  const std::vector<std::uint8_t> all_active(s.active.empty() ? n : 0, 1);
  write_dataset(trajectory.get(), "active", H5T_STD_U8LE, H5T_NATIVE_UINT8, {n},
                s.active.empty() ? all_active.data() : s.active.data());
  const std::vector<std::int32_t> no_fraction(s.fraction.empty() ? n : 0, 0);
  write_dataset(trajectory.get(), "fraction", H5T_STD_I32LE, H5T_NATIVE_INT32, {n},
                s.fraction.empty() ? no_fraction.data() : s.fraction.data());
  // H5MD `id` element (0..N-1); the XDMF sidecar also uses it as the vertex connectivity.
  if (use_int64_ids(n)) {
    std::vector<std::int64_t> id(n);
    std::iota(id.begin(), id.end(), std::int64_t{0});
    write_dataset(trajectory.get(), "id", H5T_STD_I64LE, H5T_NATIVE_INT64, {n}, id.data());
  } else {
    std::vector<std::int32_t> id(n);
    std::iota(id.begin(), id.end(), std::int32_t{0});
    write_dataset(trajectory.get(), "id", H5T_STD_I32LE, H5T_NATIVE_INT32, {n}, id.data());
  }
}

void write_h5md(const std::filesystem::path& file_path, const Snapshot& s) {
  Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create file access properties");
  // HDF5 file format 2 (H5MD recommends it), readable by any HDF5 >= 1.8.
  check(H5Pset_libver_bounds(access.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), "cannot set file format version");
  Handle file(H5Fcreate(file_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get()), H5Fclose, "cannot create file");
  {
    auto h5md = make_group(file.get(), "h5md");
    write_int_attribute(h5md.get(), "version", {1, 1}, false);
    auto author = make_group(h5md.get(), "author");
    write_string_attribute(author.get(), "name", author_name(s));
    auto creator = make_group(h5md.get(), "creator");
    write_string_attribute(creator.get(), "name", "resos");
    write_string_attribute(creator.get(), "version", RESOS_VERSION_STRING);
  }
  write_particles(file.get(), s);
  {
    auto parameters = make_group(file.get(), "parameters");
    auto text = string_type();
    for (const auto& [key, value] : s.text_parameters) {
      const char* pointer = value.c_str();
      write_dataset(parameters.get(), key, text.get(), text.get(), {}, &pointer);
    }
    for (const auto& [key, value] : s.number_parameters)
      write_dataset(parameters.get(), key, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, &value);
  }
  check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), "cannot flush file");
  file.close("cannot close file");
}

std::string xml_escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

// XDMF 3 sidecar: N vertices (Polyvertex) placed at the 3N values of the one-frame [1][N][3]
// position dataset, read whole (ParaView's Xdmf3 reader finds no points through a HyperSlab and
// its XDMF 2 reader logs "Cannot find DataItem element"), with radius, active and fraction as
// point data for ParaView's Point Gaussian or Glyph (scale by radius).
std::string xdmf_text(const std::string& h5_name, const Snapshot& s) {
  const std::size_t n = s.x.size();
  const std::string file = xml_escape(h5_name);
  const std::string ns = std::to_string(n);
  std::ostringstream out;
  out.precision(17);
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
      << "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n"
      << "  <Domain>\n"
      << "    <Grid Name=\"packing\" GridType=\"Uniform\">\n"
      << "      <Time Value=\"0\"/>\n"
      << "      <Information Name=\"box_length\" Value=\"" << s.box_length << "\"/>\n"
      << "      <Information Name=\"unit\" Value=\"" << xml_escape(s.unit) << "\"/>\n"
      << "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << ns << "\" NodesPerElement=\"1\">\n"
      << "        <DataItem Dimensions=\"" << ns << "\" NumberType=\"Int\" Precision=\"" << (use_int64_ids(n) ? 8 : 4)
      << "\" Format=\"HDF\">" << file << ":" << kId << "</DataItem>\n"
      << "      </Topology>\n"
      << "      <Geometry GeometryType=\"XYZ\">\n"
      << "        <DataItem Dimensions=\"1 " << ns << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << file
      << ":" << kPositionValue << "</DataItem>\n"
      << "      </Geometry>\n";
  struct Field {
    const char* name;
    const char* path;
    const char* type;
    int precision;
  };
  for (const Field& f : {Field{"radius", kRadius, "Float", 8}, Field{"active", kActive, "UChar", 1},
                         Field{"fraction", kFraction, "Int", 4}}) {
    out << "      <Attribute Name=\"" << f.name << "\" AttributeType=\"Scalar\" Center=\"Node\">\n"
        << "        <DataItem Dimensions=\"" << ns << "\" NumberType=\"" << f.type << "\" Precision=\"" << f.precision
        << "\" Format=\"HDF\">" << file << ":" << f.path << "</DataItem>\n"
        << "      </Attribute>\n";
  }
  out << "    </Grid>\n"
      << "  </Domain>\n"
      << "</Xdmf>\n";
  return out.str();
}

void validate(const std::filesystem::path& path, const Snapshot& s) {
  const std::string where = "snapshot " + path.string() + ": ";
  auto invalid = [&](const std::string& what) { throw std::invalid_argument(where + what); };
  const std::size_t n = s.x.size();
  if (n == 0) invalid("no spheres to write");
  if (s.y.size() != n || s.z.size() != n || s.diameter.size() != n)
    invalid("x, y, z and diameter differ in length (" + std::to_string(n) + ", " + std::to_string(s.y.size()) + ", " +
            std::to_string(s.z.size()) + ", " + std::to_string(s.diameter.size()) + ")");
  if (!s.active.empty() && s.active.size() != n)
    invalid("active has " + std::to_string(s.active.size()) + " entries for " + std::to_string(n) + " spheres");
  if (!s.fraction.empty() && s.fraction.size() != n)
    invalid("fraction has " + std::to_string(s.fraction.size()) + " entries for " + std::to_string(n) + " spheres");
  if (!std::isfinite(s.box_length) || s.box_length <= 0.0) invalid("box length must be positive and finite");
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || !std::isfinite(s.z[i]))
      invalid("sphere " + std::to_string(i) + " has a non-finite position");
    if (!std::isfinite(s.diameter[i]) || s.diameter[i] <= 0.0)
      invalid("sphere " + std::to_string(i) + " has diameter " + std::to_string(s.diameter[i]) + " (must be positive)");
    if (!s.active.empty() && s.active[i] > 1)
      invalid("sphere " + std::to_string(i) + " has active = " + std::to_string(s.active[i]) + " (must be 0 or 1)");
  }
  std::set<std::string> names;
  auto check_name = [&](const std::string& name) {
    if (name.empty() || name == "." || name.find('/') != std::string::npos)
      invalid("parameter name '" + name + "' is not a valid HDF5 name (empty, '.' or contains '/')");
    if (!names.insert(name).second) invalid("parameter '" + name + "' is given twice");
  };
  for (const auto& [key, value] : s.text_parameters) {
    check_name(key);
    if (value.find('\0') != std::string::npos) invalid("text parameter '" + key + "' contains a NUL character");
  }
  for (const auto& [key, value] : s.number_parameters) check_name(key);
}

}  // namespace

void check_snapshot_path(const std::filesystem::path& path) {
  const std::string h5_name = path.filename().string();
  auto invalid = [&](const std::string& what) { throw std::invalid_argument("snapshot " + path.string() + ": " + what); };
  if (h5_name.empty()) invalid("the path names no file");
  if (xdmf_path(path) == path) invalid("the snapshot must not have the extension .xdmf (its sidecar's)");
  // XDMF separates file and dataset with ':', so the sidecar could not name such a file.
  if (h5_name.find(':') != std::string::npos) invalid("the file name must not contain ':' (XDMF cannot reference it)");
  check_output_path(path);
  check_output_path(xdmf_path(path));
}

std::filesystem::path xdmf_path(const std::filesystem::path& h5_path) {
  auto sidecar = h5_path;
  sidecar.replace_extension(".xdmf");
  return sidecar;
}

void write_snapshot(const std::filesystem::path& path, const Snapshot& snapshot) {
  validate(path, snapshot);
  check_snapshot_path(path);  // the sidecar's path too, before the .h5 is written
  const auto sidecar = xdmf_path(path);
  {
    std::lock_guard lock(hdf5_mutex());
    QuietHdf5Errors quiet;
    write_atomically(path, [&](const std::filesystem::path& tmp) {
      try {
        write_h5md(tmp, snapshot);
      } catch (const Hdf5Failure& e) {
        throw std::runtime_error("cannot write snapshot " + path.string() + ": " + e.what());
      }
    });
  }
  try {
    write_text_atomically(sidecar, xdmf_text(path.filename().string(), snapshot));
  } catch (const std::exception& e) {
    // A snapshot without its sidecar is incomplete output: remove it too.
    std::error_code ignored;
    std::filesystem::remove(path, ignored);
    throw std::runtime_error("cannot write snapshot sidecar " + sidecar.string() + ": " + e.what());
  }
}

}  // namespace resos::io
