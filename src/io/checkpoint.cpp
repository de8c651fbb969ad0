#include <sandshot/io/checkpoint.hpp>

#include "h5_rows.hpp"

#include <hdf5.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string_view>

namespace sandshot::io {
namespace {

using namespace h5;

namespace fs = std::filesystem;
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");

[[noreturn]] void fail(const std::string& path, const std::string& reason) {
  throw std::runtime_error(path + ": " + reason);
}

void quiet_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// FNV-1a-64 over the names and values of the attributes of /state and /restart, in a fixed order:
// the same on write and on read, so that a changed attribute (a step, a counter, the case text) is
// caught like a changed dataset.
struct AttrDigest {
  std::uint64_t h = kFnvBasis;
  void bytes(const void* p, std::size_t n) { h = fnv1a(static_cast<const unsigned char*>(p), n, h); }
  template <class T>
  void add(const char* name, const T& v) {
    bytes(name, std::strlen(name) + 1);
    bytes(&v, sizeof v);
  }
  void add_text(const char* name, const std::string& t) {
    bytes(name, std::strlen(name) + 1);
    const std::uint64_t n = t.size();
    bytes(&n, sizeof n);
    bytes(t.data(), t.size());
  }
};

// The attributes that attributes_checksum covers, as read or about to be written.
struct Attributes {
  double time = 0;
  std::int64_t step = 0, next_id = 0, rebuilds = 0;
  std::uint64_t lost = 0, removed = 0, particles = 0, records = 0, case_hash = 0;
  int format_version = 0;
  std::string case_text;
  int ranks = 0;
  std::int64_t rebalances = 0, last_rebuild_step = 0;
  double last_imbalance = 1, time_at_rebuild = 0, max_radius = 0;
  std::string input_files;
  std::uint64_t digest() const {
    AttrDigest d;
    d.add("time", time);
    d.add("step", step);
    d.add("next_id", next_id);
    d.add("lost", lost);
    d.add("removed", removed);
    d.add("rebuilds", rebuilds);
    d.add("particles", particles);
    d.add("records", records);
    d.add("format_version", format_version);
    d.add("case_hash", case_hash);
    d.add_text("case_text", case_text);
    d.add("ranks", ranks);
    d.add("rebalances", rebalances);
    d.add("last_imbalance", last_imbalance);
    d.add("time_at_rebuild", time_at_rebuild);
    d.add("last_rebuild_step", last_rebuild_step);
    d.add("max_radius", max_radius);
    d.add_text("input_files", input_files);
    return d.h;
  }
};

// ---- reading -------------------------------------------------------------------------------------

struct OpenedDataset {
  Handle dset;
  hsize_t rows = 0, cols = 0;
  std::uint64_t checksum = 0;
};

// Read rows [offset, offset + rows) (independent I/O) into out (rows * cols elements).
template <class T>
void read_rows(const std::string& path, const std::string& name, const OpenedDataset& d, hsize_t offset, hsize_t rows,
               hid_t h5type, T* out) {
  if (rows == 0) return;
  Handle file_space(H5Dget_space(d.dset.get()), H5Sclose);
  const hsize_t start[2] = {offset, 0}, count[2] = {rows, d.cols};
  H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr);
  Handle mem_space(H5Screate_simple(H5Sget_simple_extent_ndims(file_space.get()), count, nullptr), H5Sclose);
  if (H5Dread(d.dset.get(), h5type, mem_space.get(), file_space.get(), H5P_DEFAULT, out) < 0)
    fail(path, "cannot read dataset " + name + " (truncated or corrupt file?)");
}

template <class T>
T read_attr(const std::string& path, hid_t obj, const char* name, hid_t type, const char* group = "/state") {
  const std::string full = std::string(group) + "/" + name;
  if (H5Aexists(obj, name) <= 0) fail(path, "missing attribute " + full);
  Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  if (H5Sget_simple_extent_npoints(space.get()) != 1) fail(path, "attribute " + full + " is not a single value");
  T v{};
  if (H5Aread(attr.get(), type, &v) < 0) fail(path, "cannot read attribute " + full);
  return v;
}

std::string read_string_attr(const std::string& path, hid_t obj, const char* name, const char* group = "/state") {
  const std::string full = std::string(group) + "/" + name;
  if (H5Aexists(obj, name) <= 0) fail(path, "missing attribute " + full);
  Handle attr(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0)
    fail(path, "attribute " + full + " is not a fixed-length string");
  Handle space(H5Aget_space(attr.get()), H5Sclose);
  if (H5Sget_simple_extent_npoints(space.get()) != 1) fail(path, "attribute " + full + " is not a single string");
  std::string buf(H5Tget_size(type.get()), '\0');
  Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem.get(), buf.size());
  H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
  if (H5Aread(attr.get(), mem.get(), buf.data()) < 0) fail(path, "cannot read attribute " + full);
  const auto end = buf.find('\0');
  if (end != std::string::npos) buf.resize(end);
  return buf;
}

// Open dataset NAME of PARENT and check its element class, shape and, for a field of the field table, its
// unit (UNIT: the table's; nullptr: the dataset is not a field).
OpenedDataset open_dataset(const std::string& path, hid_t parent, const std::string& name, H5T_class_t cls,
                           hsize_t cols, hsize_t rows_expected, bool check_rows = true, const char* unit = nullptr) {
  OpenedDataset d;
  if (H5Lexists(parent, name.c_str(), H5P_DEFAULT) <= 0) fail(path, "missing dataset " + name);
  d.dset = Handle(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!d.dset.ok()) fail(path, "cannot open dataset " + name);
  Handle type(H5Dget_type(d.dset.get()), H5Tclose);
  if (H5Tget_class(type.get()) != cls) fail(path, "dataset " + name + " has the wrong element type");
  Handle space(H5Dget_space(d.dset.get()), H5Sclose);
  const int nd = H5Sget_simple_extent_ndims(space.get());
  hsize_t dims[2] = {0, 0};
  if (nd < 1 || nd > 2) fail(path, "dataset " + name + " has rank " + std::to_string(nd));
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  d.rows = dims[0];
  d.cols = nd == 2 ? dims[1] : 1;
  if (d.cols != cols || (check_rows && d.rows != rows_expected))
    fail(path, "dataset " + name + " has shape " + std::to_string(d.rows) + " x " + std::to_string(d.cols) +
                   ", expected " + std::to_string(rows_expected) + " x " + std::to_string(cols));
  if (unit) {
    // Read as a string (read_string_attr's checks), so that a file of another unit convention is refused by name.
    const std::string got = H5Aexists(d.dset.get(), "unit") > 0 ? read_string_attr(path, d.dset.get(), "unit", ("dataset " + name).c_str()) : "";
    if (got != unit)
      fail(path, "dataset " + name + " has unit \"" + got + "\", the field table (core/fields.hpp) says \"" + unit + "\"");
  }
  if (H5Aexists(d.dset.get(), "checksum") <= 0) fail(path, "dataset " + name + " has no checksum");
  Handle attr(H5Aopen(d.dset.get(), "checksum", H5P_DEFAULT), H5Aclose);
  if (H5Aread(attr.get(), H5T_NATIVE_UINT64, &d.checksum) < 0) fail(path, "cannot read the checksum of " + name);
  return d;
}

// The case text without the keys a restart may change, as a YAML node.
YAML::Node comparable_case(const std::string& text) {
  YAML::Node root = YAML::Load(text);
  if (root.IsMap()) {
    if (root["time"].IsDefined() && root["time"].IsMap()) {
      YAML::Node t = root["time"];
      t.remove("end");
      t.remove("steps");
    }
    root.remove("output");
    root.remove("stop");  // when to end, like time.end: it decides no state, so a chain may change it
  }
  return root;
}

std::string emit(const YAML::Node& n) {
  YAML::Emitter e;
  e << n;
  return e.c_str();
}

// Keys (one level into maps) whose values differ between two case texts.
std::string case_differences(const std::string& a_text, const std::string& b_text) {
  std::vector<std::string> diffs;
  try {
    const YAML::Node a = comparable_case(a_text), b = comparable_case(b_text);
    std::set<std::string> keys;
    for (const auto* n : {&a, &b})
      if (n->IsMap())
        for (const auto& kv : *n) keys.insert(kv.first.as<std::string>());
    for (const auto& k : keys) {
      const YAML::Node va = a[k], vb = b[k];
      if (!va.IsDefined() || !vb.IsDefined()) {
        diffs.push_back(k + (va.IsDefined() ? " (only in the checkpoint)" : " (only in this case)"));
        continue;
      }
      if (emit(va) == emit(vb)) continue;
      bool listed = false;
      if (va.IsMap() && vb.IsMap()) {
        std::set<std::string> sub;
        for (const auto& kv : va) sub.insert(kv.first.as<std::string>());
        for (const auto& kv : vb) sub.insert(kv.first.as<std::string>());
        for (const auto& s : sub) {
          const YAML::Node sa = va[s], sb = vb[s];
          if (sa.IsDefined() != sb.IsDefined() || (sa.IsDefined() && emit(sa) != emit(sb))) {
            diffs.push_back(k + "." + s);
            listed = true;
          }
        }
      }
      if (!listed) diffs.push_back(k);
    }
  } catch (const std::exception&) {
    return "(the checkpoint's case text does not parse)";
  }
  std::string out;
  for (const auto& d : diffs) out += (out.empty() ? "" : ", ") + d;
  return out.empty() ? "(formatting only)" : out;
}

struct Share {
  hsize_t begin = 0, end = 0;
};
Share share_of(std::uint64_t n, int rank, int ranks) {
  const auto r = static_cast<std::uint64_t>(rank), p = static_cast<std::uint64_t>(ranks);
  return {static_cast<hsize_t>(n * r / p), static_cast<hsize_t>(n * (r + 1) / p)};
}

bool has_hdf5_signature(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  return in.gcount() == 8 && std::memcmp(sig, "\x89HDF\r\n\x1a\n", 8) == 0;
}

// A checkpoint opened and checked: its attributes (version, checksum, consistency) and every dataset opened
// with its shape checked; the same on every rank. Members close in reverse order: datasets, groups, file.
struct OpenedCheckpoint {
  struct Item {
    std::string name;
    OpenedDataset d;
  };
  Handle fapl, file, st, pg, hg, xg, rg;
  CheckpointInfo info;
  Attributes at;
  std::vector<Item> fields, history_fields, extras;
  OpenedDataset first, owner, pkey;
  OpenedDataset rank_rows, grid, owner_map, sizing, x_rebuild;
};

void open_file(const std::string& path, MPI_Comm comm, OpenedCheckpoint& c) {
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(path, "no such file");
  if (!fs::is_regular_file(path, ec)) fail(path, "not a regular file");
  if (fs::file_size(path, ec) == 0) fail(path, "empty file (0 bytes): not a checkpoint");
  if (!has_hdf5_signature(path)) fail(path, "not an HDF5 file (no HDF5 signature): not a sandshot checkpoint");
  c.fapl = Handle(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_fapl_mpio(c.fapl.get(), comm, MPI_INFO_NULL);
  c.file = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, c.fapl.get()), H5Fclose);
  if (!c.file.ok()) fail(path, "HDF5 cannot open it: truncated or corrupt file");
  if (H5Lexists(c.file.get(), "state", H5P_DEFAULT) <= 0) fail(path, "HDF5 file without /state: not a sandshot checkpoint");
  c.st = Handle(H5Gopen2(c.file.get(), "state", H5P_DEFAULT), H5Gclose);
  if (!c.st.ok()) fail(path, "cannot open /state");
}

// The attributes of /state and /restart, their checksum and their consistency.
void read_attributes(const std::string& path, OpenedCheckpoint& c) {
  CheckpointInfo& info = c.info;
  Attributes& at = c.at;
  const hid_t st = c.st.get();
  info.format_version = at.format_version = read_attr<int>(path, st, "format_version", H5T_NATIVE_INT);
  if (info.format_version != kCheckpointFormatVersion)
    fail(path,
         "checkpoint format version " + std::to_string(info.format_version) + ", this sandshot reads version " +
             std::to_string(kCheckpointFormatVersion) +
             (info.format_version < kCheckpointFormatVersion
                  ? " (written by an older sandshot: finish that run with the version that wrote it, or start afresh)"
                  : " (written by a newer sandshot)"));
  at.step = read_attr<std::int64_t>(path, st, "step", H5T_NATIVE_INT64);
  at.time = read_attr<double>(path, st, "time", H5T_NATIVE_DOUBLE);
  at.particles = read_attr<std::uint64_t>(path, st, "particles", H5T_NATIVE_UINT64);
  at.records = read_attr<std::uint64_t>(path, st, "records", H5T_NATIVE_UINT64);
  at.case_hash = read_attr<std::uint64_t>(path, st, "case_hash", H5T_NATIVE_UINT64);
  at.case_text = read_string_attr(path, st, "case_text");
  at.next_id = read_attr<std::int64_t>(path, st, "next_id", H5T_NATIVE_INT64);
  at.lost = read_attr<std::uint64_t>(path, st, "lost", H5T_NATIVE_UINT64);
  at.removed = read_attr<std::uint64_t>(path, st, "removed", H5T_NATIVE_UINT64);
  at.rebuilds = read_attr<std::int64_t>(path, st, "rebuilds", H5T_NATIVE_INT64);
  for (const char* g : {"particles", "history", "extra", "restart"})
    if (H5Lexists(c.file.get(), g, H5P_DEFAULT) <= 0) fail(path, std::string("missing group /") + g);
  c.pg = Handle(H5Gopen2(c.file.get(), "particles", H5P_DEFAULT), H5Gclose);
  c.hg = Handle(H5Gopen2(c.file.get(), "history", H5P_DEFAULT), H5Gclose);
  c.xg = Handle(H5Gopen2(c.file.get(), "extra", H5P_DEFAULT), H5Gclose);
  c.rg = Handle(H5Gopen2(c.file.get(), "restart", H5P_DEFAULT), H5Gclose);
  const hid_t rg = c.rg.get();
  at.ranks = read_attr<int>(path, rg, "ranks", H5T_NATIVE_INT, "/restart");
  at.rebalances = read_attr<std::int64_t>(path, rg, "rebalances", H5T_NATIVE_INT64, "/restart");
  at.last_imbalance = read_attr<double>(path, rg, "last_imbalance", H5T_NATIVE_DOUBLE, "/restart");
  at.time_at_rebuild = read_attr<double>(path, rg, "time_at_rebuild", H5T_NATIVE_DOUBLE, "/restart");
  at.last_rebuild_step = read_attr<std::int64_t>(path, rg, "last_rebuild_step", H5T_NATIVE_INT64, "/restart");
  at.max_radius = read_attr<double>(path, rg, "max_radius", H5T_NATIVE_DOUBLE, "/restart");
  at.input_files = read_string_attr(path, rg, "input_files", "/restart");
  const auto stored_digest = read_attr<std::uint64_t>(path, rg, "attributes_checksum", H5T_NATIVE_UINT64, "/restart");
  if (stored_digest != at.digest())
    fail(path,
         "checksum mismatch in the attributes of /state and /restart (step, counters, case text: corrupt or edited "
         "file)");
  // Values no run writes (the checksum holds, so the file was written so): refused all the same.
  if (at.step < 0 || !(at.time >= 0) || at.next_id < 0 || at.rebuilds < 0 || at.ranks < 1 || at.ranks > (1 << 24) ||
      at.last_rebuild_step < 0 || at.last_rebuild_step > at.step || !(at.time_at_rebuild <= at.time) ||
      at.particles > static_cast<std::uint64_t>(at.next_id))
    fail(path, "inconsistent /state attributes (step " + std::to_string(at.step) + ", next_id " +
                   std::to_string(at.next_id) + ", particles " + std::to_string(at.particles) + ")");
  info.step = static_cast<long>(at.step);
  info.time = at.time;
  info.particles = at.particles;
  info.records = at.records;
  info.case_hash = at.case_hash;
  info.case_text = at.case_text;
  info.input_files = at.input_files;
  info.ranks = at.ranks;
}

// Phase 1 (same on every rank): open every dataset and check its shape.
void open_datasets(const std::string& path, OpenedCheckpoint& c) {
  const hsize_t n = c.info.particles, m = c.info.records;
#define SANDSHOT_CKPT_OPEN(type, name, unit, phases, meaning)                                            \
  if constexpr (has_phase(phases, in_checkpoint))                                                       \
    c.fields.push_back({#name, open_dataset(path, c.pg.get(), #name, Elem<type>::cls, Elem<type>::cols, n, true, unit)});
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_CKPT_OPEN)
#undef SANDSHOT_CKPT_OPEN
  c.first = open_dataset(path, c.hg.get(), "first", H5T_INTEGER, 1, n);
  c.owner = open_dataset(path, c.hg.get(), "owner_id", H5T_INTEGER, 1, m);
  c.pkey = open_dataset(path, c.hg.get(), "partner_key", H5T_INTEGER, 1, m);
#define SANDSHOT_CKPT_OPEN_HISTORY(type, name, unit, phases, meaning)                                    \
  if constexpr (has_phase(phases, in_checkpoint))                                                       \
    c.history_fields.push_back({#name, open_dataset(path, c.hg.get(), #name, Elem<type>::cls, Elem<type>::cols, m, true, unit)});
  SANDSHOT_HISTORY_FIELDS(SANDSHOT_CKPT_OPEN_HISTORY)
#undef SANDSHOT_CKPT_OPEN_HISTORY
  const hid_t xg = c.xg.get();
  H5G_info_t ginfo{};
  H5Gget_info(xg, &ginfo);
  for (hsize_t k = 0; k < ginfo.nlinks; ++k) {
    const ssize_t len = H5Lget_name_by_idx(xg, ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    if (len < 0) fail(path, "cannot list /extra");
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    H5Lget_name_by_idx(xg, ".", H5_INDEX_NAME, H5_ITER_INC, k, name.data(), name.size(), H5P_DEFAULT);
    name.resize(static_cast<std::size_t>(len));
    c.extras.push_back({name, open_dataset(path, xg, name, H5T_FLOAT, 1, 0, false)});
  }
  const hid_t rg = c.rg.get();
  c.rank_rows = open_dataset(path, rg, "rank_particles", H5T_INTEGER, 1, static_cast<hsize_t>(c.at.ranks));
  c.grid = open_dataset(path, rg, "blocks", H5T_INTEGER, 1, 3);
  c.owner_map = open_dataset(path, rg, "owners", H5T_INTEGER, 1, 0, false);
  c.sizing = open_dataset(path, rg, "min_radius", H5T_FLOAT, 1, 0, false);
  c.x_rebuild = open_dataset(path, rg, "x_at_rebuild", H5T_FLOAT, 3, n);
  if (c.owner_map.rows > 200000 || c.sizing.rows > 100000)
    fail(path, "/restart/owners or /restart/min_radius is implausibly long");
}

// Phase 2, one rank: read its share into `local` and append the checksum of every dataset read, in the order of
// expected_checksums(). Verification alone (keep false) keeps only the ids (for the history owner check) and reads
// every other dataset through one scratch buffer: a checkpoint of a large run must not double the run's memory.
class ShareReader {
 public:
  ShareReader(const std::string& path, const OpenedCheckpoint& c, int me, int np, bool keep)
      : path_(path), c_(c), me_(me), np_(np), keep_(keep) {}

  std::vector<std::uint64_t> read(SimulationState& local) {
    read_restart_tables(local);
    read_particles(local.particles);
    read_history(local.particles, local.records);
    read_extra(local);
    read_continuation(local.continuation);
    return std::move(sums_);
  }

 private:
  template <class T>
  T* rows_of(T* field_data, hsize_t nrows, std::size_t bytes_per_row, bool keep) {
    if (keep) return field_data;
    scratch_.resize((static_cast<std::size_t>(nrows) * bytes_per_row + sizeof(double) - 1) / sizeof(double));
    return reinterpret_cast<T*>(scratch_.data());
  }

  // The small /restart datasets, whole on every rank (rank 0's checksums count), and this rank's share: on the
  // rank count that wrote it, each rank reads back its own rows (the particles it owned).
  void read_restart_tables(SimulationState& local) {
    per_rank_.resize(static_cast<std::size_t>(c_.at.ranks));
    owners_.resize(static_cast<std::size_t>(c_.owner_map.rows));
    auto& cont = local.continuation;
    cont.min_radius.resize(static_cast<std::size_t>(c_.sizing.rows));
    read_rows(path_, "rank_particles", c_.rank_rows, 0, c_.rank_rows.rows, H5T_NATIVE_INT64, per_rank_.data());
    read_rows(path_, "blocks", c_.grid, 0, 3, H5T_NATIVE_INT32, blocks_.data());
    read_rows(path_, "owners", c_.owner_map, 0, c_.owner_map.rows, H5T_NATIVE_INT32, owners_.data());
    read_rows(path_, "min_radius", c_.sizing, 0, c_.sizing.rows, H5T_NATIVE_DOUBLE, cont.min_radius.data());
    restart_sums_ = {row_checksum(per_rank_.data(), per_rank_.size(), sizeof(std::int64_t), 0),
                     row_checksum(blocks_.data(), blocks_.size(), sizeof(std::int32_t), 0),
                     row_checksum(owners_.data(), owners_.size(), sizeof(std::int32_t), 0),
                     row_checksum(cont.min_radius.data(), cont.min_radius.size(), sizeof(double), 0)};
    if (me_ != 0) std::fill(restart_sums_.begin(), restart_sums_.end(), 0);
    const hsize_t n = c_.info.particles;
    std::uint64_t total = 0;
    bool own_rows = c_.at.ranks == np_;
    for (const auto count : per_rank_) {
      own_rows = own_rows && count >= 0;
      total += static_cast<std::uint64_t>(std::max<std::int64_t>(count, 0));
    }
    if (total != n) fail(path_, "/restart/rank_particles does not add up to the particle count");
    sh_ = share_of(n, me_, np_);
    if (own_rows) {
      hsize_t begin = 0;
      for (int r = 0; r < me_; ++r) begin += static_cast<hsize_t>(per_rank_[static_cast<std::size_t>(r)]);
      sh_ = {begin, begin + static_cast<hsize_t>(per_rank_[static_cast<std::size_t>(me_)])};
    }
    rows_ = sh_.end - sh_.begin;
  }

  void read_particles(ParticleStore& p) {
    if (keep_) {
      p.resize(static_cast<std::size_t>(rows_));
      p.n_local = static_cast<std::size_t>(rows_);
    } else {
      p.gid.resize(static_cast<std::size_t>(rows_));
    }
    p.n_ghost = 0;
    std::size_t fi = 0;
#define SANDSHOT_CKPT_READ(type, name, unit, phases, meaning)                                                      \
  if constexpr (has_phase(phases, in_checkpoint)) {                                                                \
    auto* out = rows_of(reinterpret_cast<Elem<type>::scalar*>(p.name.data()), rows_, sizeof(type),                  \
                        keep_ || std::string_view(#name) == "gid");                                                \
    read_rows(path_, #name, c_.fields[fi].d, sh_.begin, rows_, Elem<type>::h5(), out);                             \
    sums_.push_back(row_checksum(out, static_cast<std::size_t>(rows_), Elem<type>::cols * sizeof(Elem<type>::scalar), \
                                 sh_.begin));                                                                      \
    ++fi;                                                                                                          \
  } else {                                                                                                         \
    std::fill(p.name.begin(), p.name.end(), field_zero<type>());                                                   \
  }
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_CKPT_READ)
#undef SANDSHOT_CKPT_READ
  }

  // History of exactly these owners: records [first[begin], first[end]) (or M at the end).
  void read_history(const ParticleStore& p, neighbor::HistoryRecords& rec) {
    const hsize_t n = c_.info.particles, m = c_.info.records;
    std::vector<std::int64_t> fr(static_cast<std::size_t>(rows_) + 1, static_cast<std::int64_t>(m));
    const hsize_t extra_row = sh_.end < n ? 1 : 0;
    read_rows(path_, "first", c_.first, sh_.begin, rows_ + extra_row, H5T_NATIVE_INT64, fr.data());
    sums_.push_back(row_checksum(fr.data(), static_cast<std::size_t>(rows_), sizeof(std::int64_t), sh_.begin));
    const std::int64_t r0 = fr.front(), r1 = fr.back();
    if (r0 < 0 || r1 < r0 || static_cast<hsize_t>(r1) > m) fail(path_, "/history/first is inconsistent");
    const auto nrec = static_cast<hsize_t>(r1 - r0);
    rec.offset.resize(static_cast<std::size_t>(rows_) + 1);
    for (std::size_t k = 0; k <= rows_; ++k) {
      rec.offset[k] = static_cast<Index>(fr[k] - r0);
      if (k > 0 && rec.offset[k] < rec.offset[k - 1]) fail(path_, "/history/first is not increasing");
    }
    std::vector<std::int64_t> owners_of(static_cast<std::size_t>(nrec));
    const auto rb = static_cast<hsize_t>(r0);
    read_rows(path_, "owner_id", c_.owner, rb, nrec, H5T_NATIVE_INT64, owners_of.data());
    sums_.push_back(row_checksum(owners_of.data(), owners_of.size(), sizeof(std::int64_t), rb));
    for (std::size_t k = 0; k < rows_; ++k)
      for (Index j = rec.offset[k]; j < rec.offset[k + 1]; ++j)
        if (owners_of[static_cast<std::size_t>(j)] != p.gid[k])
          fail(path_, "/history/owner_id does not match the particle ids (record " + std::to_string(rb + static_cast<hsize_t>(j)) + ")");
    owners_of = {};
    if (keep_) rec.partner_key.resize(static_cast<std::size_t>(nrec));
    auto* keys = rows_of(rec.partner_key.data(), nrec, sizeof(std::int64_t), keep_);
    read_rows(path_, "partner_key", c_.pkey, rb, nrec, H5T_NATIVE_INT64, keys);
    sums_.push_back(row_checksum(keys, static_cast<std::size_t>(nrec), sizeof(std::int64_t), rb));
    // Each history field as a column, then into the records (fields a checkpoint does not hold stay zero).
    if (keep_) rec.history.assign(static_cast<std::size_t>(nrec), contact::ContactHistory{});
    std::size_t hf = 0;
#define SANDSHOT_CKPT_READ_HISTORY(type, name, unit, phases, meaning)                                               \
  if constexpr (has_phase(phases, in_checkpoint)) {                                                                 \
    std::vector<type> column(keep_ ? static_cast<std::size_t>(nrec) : 0);                                          \
    auto* out = rows_of(column.data(), nrec, sizeof(type), keep_);                                                 \
    read_rows(path_, #name, c_.history_fields[hf].d, rb, nrec, Elem<type>::h5(), reinterpret_cast<Elem<type>::scalar*>(out)); \
    sums_.push_back(row_checksum(out, static_cast<std::size_t>(nrec), sizeof(type), rb));                          \
    for (std::size_t k = 0; k < column.size(); ++k) rec.history[k].name = column[k];                               \
    ++hf;                                                                                                           \
  }
    SANDSHOT_HISTORY_FIELDS(SANDSHOT_CKPT_READ_HISTORY)
#undef SANDSHOT_CKPT_READ_HISTORY
  }

  // Extra state: every rank reads all of it; rank 0's checksum counts.
  void read_extra(SimulationState& local) {
    for (const auto& e : c_.extras) {
      std::vector<double> v(static_cast<std::size_t>(e.d.rows));
      read_rows(path_, e.name, e.d, 0, e.d.rows, H5T_NATIVE_DOUBLE, v.data());
      sums_.push_back(me_ == 0 ? row_checksum(v.data(), v.size(), sizeof(double), 0) : 0);
      local.extra[e.name] = std::move(v);
    }
  }

  // Positions at the last rebuild (this rank's rows) and the rest of the continuation.
  void read_continuation(ContinuationState& cont) {
    if (keep_) cont.x_at_rebuild.resize(static_cast<std::size_t>(rows_));
    auto* xr = rows_of(cont.x_at_rebuild.data(), rows_, sizeof(Vec3), keep_);
    read_rows(path_, "x_at_rebuild", c_.x_rebuild, sh_.begin, rows_, H5T_NATIVE_DOUBLE, reinterpret_cast<double*>(xr));
    sums_.insert(sums_.end(), restart_sums_.begin(), restart_sums_.end());
    sums_.push_back(row_checksum(xr, static_cast<std::size_t>(rows_), sizeof(Vec3), sh_.begin));
    const Attributes& at = c_.at;
    cont.present = true;
    cont.ranks = at.ranks;
    cont.blocks = {blocks_[0], blocks_[1], blocks_[2]};
    cont.owners.assign(owners_.begin(), owners_.end());
    cont.rebalances = static_cast<long>(at.rebalances);
    cont.last_imbalance = at.last_imbalance;
    cont.time_at_rebuild = at.time_at_rebuild;
    cont.last_rebuild_step = static_cast<long>(at.last_rebuild_step);
    cont.max_radius = at.max_radius;
  }

  const std::string& path_;
  const OpenedCheckpoint& c_;
  int me_, np_;
  bool keep_;
  Share sh_;
  hsize_t rows_ = 0;
  std::vector<double> scratch_;
  std::vector<std::uint64_t> sums_, restart_sums_;
  std::vector<std::int64_t> per_rank_;
  std::array<std::int32_t, 3> blocks_{};
  std::vector<std::int32_t> owners_;
};

// The stored checksum of every dataset and its name, in the order ShareReader appends its sums.
void expected_checksums(const OpenedCheckpoint& c, std::vector<std::uint64_t>& expected, std::vector<std::string>& names) {
  for (const auto& f : c.fields) {
    expected.push_back(f.d.checksum);
    names.push_back("/particles/" + f.name);
  }
  for (const auto* d : {&c.first, &c.owner, &c.pkey}) expected.push_back(d->checksum);
  for (const char* nm : {"first", "owner_id", "partner_key"}) names.push_back(std::string("/history/") + nm);
  for (const auto& f : c.history_fields) {
    expected.push_back(f.d.checksum);
    names.push_back("/history/" + f.name);
  }
  for (const auto& e : c.extras) {
    expected.push_back(e.d.checksum);
    names.push_back("/extra/" + e.name);
  }
  for (const auto* d : {&c.rank_rows, &c.grid, &c.owner_map, &c.sizing, &c.x_rebuild}) expected.push_back(d->checksum);
  for (const char* nm : {"rank_particles", "blocks", "owners", "min_radius", "x_at_rebuild"})
    names.push_back(std::string("/restart/") + nm);
}

// Open and check a checkpoint; read this rank's share into `state` (if given); verify all checksums.
CheckpointInfo read_impl(const std::string& path, MPI_Comm comm, SimulationState* state) {
  quiet_hdf5();
  int me = 0, np = 1;
  MPI_Comm_rank(comm, &me);
  MPI_Comm_size(comm, &np);
  OpenedCheckpoint c;
  open_file(path, comm, c);
  read_attributes(path, c);
  open_datasets(path, c);

  // Phase 2: read this rank's share, checksum it; errors are agreed on by all ranks.
  std::string error;
  std::vector<std::uint64_t> sums;
  SimulationState local;
  try {
    sums = ShareReader(path, c, me, np, state != nullptr).read(local);
  } catch (const std::exception& e) {
    error = e.what();
  }
  int bad = error.empty() ? 0 : 1, any_bad = 0;
  MPI_Allreduce(&bad, &any_bad, 1, MPI_INT, MPI_MAX, comm);
  if (any_bad) throw std::runtime_error(error.empty() ? path + ": read failed on another rank (truncated or corrupt file?)" : error);
  std::vector<std::uint64_t> expected;
  std::vector<std::string> names;
  expected_checksums(c, expected, names);
  std::vector<std::uint64_t> total(sums.size());
  MPI_Allreduce(sums.data(), total.data(), static_cast<int>(sums.size()), MPI_UINT64_T, MPI_SUM, comm);
  for (std::size_t k = 0; k < total.size(); ++k)
    if (total[k] != expected[k]) fail(path, "checksum mismatch in " + names[k] + " (corrupt file)");
  if (state) {
    local.time = c.info.time;
    local.step = c.info.step;
    local.next_id = static_cast<GlobalId>(c.at.next_id);
    local.lost = static_cast<std::size_t>(c.at.lost);
    local.removed = static_cast<std::size_t>(c.at.removed);
    local.rebuilds = static_cast<long>(c.at.rebuilds);
    *state = std::move(local);
  }
  return c.info;
}

// "hash bytes path" lines by path.
std::map<std::string, std::string> digest_lines(const std::string& text) {
  std::map<std::string, std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const auto a = line.find(' '), b = a == std::string::npos ? a : line.find(' ', a + 1);
    if (b != std::string::npos) out[line.substr(b + 1)] = line.substr(0, b);
  }
  return out;
}

void check_inputs(const std::string& path, const CheckpointInfo& info, const CaseConfig& config, MPI_Comm comm) {
  const std::string now_text = input_files_digest(config, comm);
  if (now_text == info.input_files) return;
  const auto saved = digest_lines(info.input_files), now = digest_lines(now_text);
  std::string diffs;
  for (const auto& [file, d] : now) {
    const auto it = saved.find(file);
    if (it == saved.end())
      diffs += (diffs.empty() ? "" : "; ") + file + " (not read by the checkpoint's case)";
    else if (it->second != d)
      diffs += (diffs.empty() ? "" : "; ") + file + " (content hash and size " + it->second + " in the checkpoint, " +
               d + " now)";
  }
  for (const auto& [file, d] : saved)
    if (!now.count(file))
      diffs += (diffs.empty() ? "" : "; ") + file + " (read by the checkpoint's case, not by this one)";
  fail(path, "checkpoint of another case: an input file changed since it was written: " + diffs +
                 ". A restart must read the same meshes and data files");
}

void check_case(const std::string& path, const CheckpointInfo& info, const CaseConfig& config, MPI_Comm comm) {
  // Hashed again from the stored text, not taken from the stored hash: the rule of what may change (a
  // key left out of the hash) can widen between versions without orphaning the checkpoints of a chain.
  const std::uint64_t saved = case_hash(info.case_text), now = case_hash(config.text);
  if (saved != now)
    fail(path, "checkpoint of another case (case_hash " + std::to_string(saved) + " != " + std::to_string(now) + " of " +
                   config.file + "); keys that differ: " +
                   case_differences(info.case_text, config.text) +
                   ". Only time.end, time.steps, stop.* and output.* may change on restart");
  check_inputs(path, info, config, comm);
}

// Dense attribute storage: the case text and the input list can be long.
Handle gcpl_dense() {
  Handle gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
  H5Pset_attr_phase_change(gcpl.get(), 0, 0);
  return gcpl;
}

std::string ckpt_name(long step) { return "ckpt-" + std::to_string(step) + ".h5"; }

long step_of(const std::string& name) {
  static const std::regex re(R"(ckpt-([0-9]+)\.h5)");
  std::smatch m;
  if (!std::regex_match(name, m, re)) return -1;
  try {
    return std::stol(m[1].str());
  } catch (const std::exception&) {
    return -1;
  }
}

}  // namespace

std::uint64_t case_hash(const std::string& case_text) {
  std::string canon;
  try {
    canon = emit(comparable_case(case_text));
  } catch (const std::exception&) {
    canon = case_text;
  }
  return fnv1a(reinterpret_cast<const unsigned char*>(canon.data()), canon.size());
}

std::string input_files_digest(const CaseConfig& config, MPI_Comm comm) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  std::string text;
  if (me == 0) {
    std::vector<std::string> files;
    for (const auto& w : config.walls)
      if (!w.path.empty()) files.push_back(w.path);
    for (const auto& b : config.particles)
      if (!b.path.empty()) files.push_back(b.path);
    // Hashed once per file version: a run checkpoints many times, and a data file may be large.
    static std::map<std::string, std::pair<std::string, std::string>> cache;  // path -> (size:mtime, line)
    for (const auto& f : files) {
      std::error_code ec;
      const auto size = fs::file_size(f, ec);
      const auto mtime = fs::last_write_time(f, ec).time_since_epoch().count();
      const std::string stamp = ec ? "?" : std::to_string(size) + ":" + std::to_string(mtime);
      auto it = cache.find(f);
      if (ec || it == cache.end() || it->second.first != stamp) {
        std::ifstream in(f, std::ios::binary);
        std::uint64_t h = kFnvBasis, bytes = 0;
        std::vector<char> buf(std::size_t{1} << 20);
        while (in) {
          in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
          const auto got = static_cast<std::size_t>(in.gcount());
          h = fnv1a(reinterpret_cast<const unsigned char*>(buf.data()), got, h);
          bytes += got;
        }
        char line[64];
        std::snprintf(line, sizeof line, "%016llx %llu ", static_cast<unsigned long long>(h),
                      static_cast<unsigned long long>(bytes));
        const std::string entry = std::string(in.bad() || !fs::is_regular_file(f, ec) ? "unreadable 0 " : line) + f;
        it = cache.insert_or_assign(f, std::make_pair(stamp, entry)).first;
      }
      text += it->second.second + "\n";
    }
  }
  int len = static_cast<int>(text.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, comm);
  text.resize(static_cast<std::size_t>(len));
  MPI_Bcast(text.data(), len, MPI_CHAR, 0, comm);
  return text;
}

static void write_checkpoint_file(const std::string& path, const SimulationState& state,
                                  const CaseConfig& config, MPI_Comm comm, int format_version);

void write_checkpoint(const std::string& path, const SimulationState& state, const CaseConfig& config,
                      MPI_Comm comm, int format_version) {
  try {
    write_checkpoint_file(path, state, config, comm, format_version);
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    if (what.rfind(path, 0) == 0) throw;
    throw std::runtime_error(path + ": " + what);  // which file could not be written
  }
}

static void write_checkpoint_file(const std::string& path, const SimulationState& state,
                                  const CaseConfig& config, MPI_Comm comm, int format_version) {
  quiet_hdf5();
  const ParticleStore& p = state.particles;
  const std::size_t nl = p.n_local;
  const auto& rec = state.records;
  if (rec.offset.size() != nl + 1) throw std::runtime_error(path + ": history records do not match the particles");
  const auto nrec = static_cast<unsigned long long>(rec.partner_key.size());
  const unsigned long long counts[2] = {static_cast<unsigned long long>(nl), nrec};
  unsigned long long offsets[2] = {0, 0}, totals[2] = {0, 0};
  int me = 0;
  MPI_Comm_rank(comm, &me);
  MPI_Exscan(counts, offsets, 2, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
  if (me == 0) offsets[0] = offsets[1] = 0;
  MPI_Allreduce(counts, totals, 2, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);

  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL);
  H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST);  // dense attributes (long case text)
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
  if (!file.ok()) throw std::runtime_error(path + ": cannot create the checkpoint file");
  {
    Handle st(H5Gcreate2(file.get(), "state", H5P_DEFAULT, gcpl_dense().get(), H5P_DEFAULT), H5Gclose);
    const std::int64_t step = state.step, next_id = state.next_id, rebuilds = state.rebuilds;
    const std::uint64_t lost = state.lost, removed = state.removed, hash = case_hash(config.text);
    write_attr(st.get(), "time", H5T_NATIVE_DOUBLE, &state.time);
    write_attr(st.get(), "step", H5T_NATIVE_INT64, &step);
    write_attr(st.get(), "next_id", H5T_NATIVE_INT64, &next_id);
    write_attr(st.get(), "lost", H5T_NATIVE_UINT64, &lost);
    write_attr(st.get(), "removed", H5T_NATIVE_UINT64, &removed);
    write_attr(st.get(), "rebuilds", H5T_NATIVE_INT64, &rebuilds);
    write_attr(st.get(), "particles", H5T_NATIVE_UINT64, &totals[0]);
    write_attr(st.get(), "records", H5T_NATIVE_UINT64, &totals[1]);
    write_attr(st.get(), "format_version", H5T_NATIVE_INT, &format_version);
    write_attr(st.get(), "case_hash", H5T_NATIVE_UINT64, &hash);
    write_string_attr(st.get(), "case_text", config.text);
    write_string_attr(st.get(), "sandshot_version", SANDSHOT_VERSION);
  }
  {
    Handle g(H5Gcreate2(file.get(), "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
#define SANDSHOT_CKPT_WRITE(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_checkpoint)) write_field(g.get(), #name, p.name, nl, totals[0], offsets[0], comm, unit, meaning);
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_CKPT_WRITE)
#undef SANDSHOT_CKPT_WRITE
  }
  {
    Handle g(H5Gcreate2(file.get(), "history", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    std::vector<std::int64_t> first(nl), owner(static_cast<std::size_t>(nrec));
    for (std::size_t i = 0; i < nl; ++i) {
      first[i] = static_cast<std::int64_t>(offsets[1]) + rec.offset[i];
      for (Index k = rec.offset[i]; k < rec.offset[i + 1]; ++k) owner[static_cast<std::size_t>(k)] = p.gid[i];
    }
    write_field(g.get(), "first", first, nl, totals[0], offsets[0], comm, "1",
                "index of particle k's first record (its records end at first[k+1], or at the record count)");
    write_field(g.get(), "owner_id", owner, owner.size(), totals[1], offsets[1], comm, "1",
                "gid of the particle that owns the record");
    write_field(g.get(), "partner_key", rec.partner_key, owner.size(), totals[1], offsets[1], comm, "1",
                "the contact's other side: a particle's gid, or a wall primitive's key (negative)");
#define SANDSHOT_CKPT_WRITE_HISTORY(type, name, unit, phases, meaning)                                   \
  if constexpr (has_phase(phases, in_checkpoint)) {                                                     \
    std::vector<type> column(rec.history.size());                                                       \
    for (std::size_t k = 0; k < column.size(); ++k) column[k] = rec.history[k].name;                    \
    write_field(g.get(), #name, column, owner.size(), totals[1], offsets[1], comm, unit, meaning);      \
  }
    SANDSHOT_HISTORY_FIELDS(SANDSHOT_CKPT_WRITE_HISTORY)
#undef SANDSHOT_CKPT_WRITE_HISTORY
  }
  {
    Handle g(H5Gcreate2(file.get(), "extra", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    for (const auto& [name, v] : state.extra)  // same on every rank; rank 0 writes the values
      write_field(g.get(), name.c_str(), v, me == 0 ? v.size() : 0, v.size(), 0, comm);
  }
  {
    // /restart: the continuation state (a state without one continues from its own positions).
    const ContinuationState& c = state.continuation;
    const bool have = c.present && c.x_at_rebuild.size() == nl;
    Handle g(H5Gcreate2(file.get(), "restart", H5P_DEFAULT, gcpl_dense().get(), H5P_DEFAULT), H5Gclose);
    int np = 1;
    MPI_Comm_size(comm, &np);
    const std::int64_t mine = static_cast<std::int64_t>(nl);
    std::vector<std::int64_t> per_rank(static_cast<std::size_t>(np));
    MPI_Allgather(&mine, 1, MPI_INT64_T, per_rank.data(), 1, MPI_INT64_T, comm);
    const std::vector<std::int32_t> blocks = {c.blocks[0], c.blocks[1], c.blocks[2]};
    const std::vector<std::int32_t> owners(c.owners.begin(), c.owners.end());
    const auto all = [&](const auto& v) { return me == 0 ? v.size() : std::size_t{0}; };
    write_field(g.get(), "rank_particles", per_rank, all(per_rank), per_rank.size(), 0, comm, "1",
                "particles of each rank of the writing run, in file order");
    write_field(g.get(), "blocks", blocks, all(blocks), blocks.size(), 0, comm, "1", "the block grid of the decomposition");
    write_field(g.get(), "owners", owners, all(owners), owners.size(), 0, comm, "1", "owner rank of each block");
    write_field(g.get(), "min_radius", c.min_radius, all(c.min_radius), c.min_radius.size(), 0, comm, "m",
                "per material, the smallest radius that sized the time step (inf: none)");
    const char* rebuild_meaning = "each particle's position at the last neighbour rebuild";
    if (have) {
      write_field(g.get(), "x_at_rebuild", c.x_at_rebuild, nl, totals[0], offsets[0], comm, "m", rebuild_meaning);
    } else {
      write_field(g.get(), "x_at_rebuild", p.x, nl, totals[0], offsets[0], comm, "m", rebuild_meaning);
    }
    Attributes at;
    at.time = state.time;
    at.step = state.step;
    at.next_id = state.next_id;
    at.rebuilds = state.rebuilds;
    at.lost = state.lost;
    at.removed = state.removed;
    at.particles = totals[0];
    at.records = totals[1];
    at.case_hash = case_hash(config.text);
    at.format_version = format_version;
    at.case_text = config.text;
    at.ranks = np;
    at.rebalances = c.rebalances;
    at.last_imbalance = c.last_imbalance;
    at.time_at_rebuild = have ? c.time_at_rebuild : state.time;
    at.last_rebuild_step = have ? c.last_rebuild_step : state.step;
    at.max_radius = c.max_radius;
    at.input_files = input_files_digest(config, comm);
    const std::uint64_t digest = at.digest();
    write_attr(g.get(), "ranks", H5T_NATIVE_INT, &at.ranks);
    write_attr(g.get(), "rebalances", H5T_NATIVE_INT64, &at.rebalances);
    write_attr(g.get(), "last_imbalance", H5T_NATIVE_DOUBLE, &at.last_imbalance);
    write_attr(g.get(), "time_at_rebuild", H5T_NATIVE_DOUBLE, &at.time_at_rebuild);
    write_attr(g.get(), "last_rebuild_step", H5T_NATIVE_INT64, &at.last_rebuild_step);
    write_attr(g.get(), "max_radius", H5T_NATIVE_DOUBLE, &at.max_radius);
    write_string_attr(g.get(), "input_files", at.input_files);
    write_attr(g.get(), "attributes_checksum", H5T_NATIVE_UINT64, &digest);
  }
  file.reset();
}

CheckpointInfo verify_checkpoint(const std::string& path, MPI_Comm comm) { return read_impl(path, comm, nullptr); }

SimulationState read_checkpoint(const std::string& path, const CaseConfig& config, MPI_Comm comm) {
  SimulationState state;
  const CheckpointInfo info = read_impl(path, comm, &state);
  check_case(path, info, config, comm);
  return state;
}

std::string save_checkpoint(const std::string& dir, SimulationState state, const CaseConfig& config,
                            MPI_Comm comm, long keep) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  if (me == 0) fs::create_directories(dir);
  MPI_Barrier(comm);
  const std::string final_path = (fs::path(dir) / ckpt_name(state.step)).string();
  const std::string tmp = final_path + ".tmp";
  write_checkpoint(tmp, state, config, comm);
  const long step = state.step;
  state = SimulationState{};
  const CheckpointInfo info = verify_checkpoint(tmp, comm);
  if (info.step != step) fail(tmp, "verification read back another step");
  MPI_Barrier(comm);
  int ok = 1;
  std::string why;
  if (me == 0) {
    std::error_code ec;
    fs::rename(tmp, final_path, ec);
    if (ec) {
      ok = 0;
      why = ec.message();
    } else {
      const auto all = list_checkpoints(dir);
      const std::size_t k = static_cast<std::size_t>(std::max(1L, keep));
      for (std::size_t i = 0; i + k < all.size(); ++i) fs::remove(all[i], ec);
      for (const auto& e : fs::directory_iterator(dir, ec)) {  // leftovers of interrupted writes
        const std::string name = e.path().filename().string();
        if (name.size() > 4 && name.ends_with(".h5.tmp")) fs::remove(e.path(), ec);
      }
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, comm);
  if (!ok) fail(final_path, "cannot rename the verified temporary file: " + why);
  return final_path;
}

std::vector<std::string> list_checkpoints(const std::string& dir) {
  std::vector<std::pair<long, std::string>> found;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return {};
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const long s = step_of(e.path().filename().string());
    if (s >= 0 && e.is_regular_file(ec)) found.emplace_back(s, e.path().string());
  }
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  for (auto& f : found) out.push_back(std::move(f.second));
  return out;
}

std::string latest_checkpoint(const std::string& dir, const CaseConfig& config, MPI_Comm comm,
                              std::vector<std::string>* skipped) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  // Rank 0's listing decides (all ranks then try the same files).
  std::string joined;
  if (me == 0)
    for (const auto& f : list_checkpoints(dir)) joined += f + '\n';
  int len = static_cast<int>(joined.size());
  MPI_Bcast(&len, 1, MPI_INT, 0, comm);
  joined.resize(static_cast<std::size_t>(len));
  MPI_Bcast(joined.data(), len, MPI_CHAR, 0, comm);
  std::vector<std::string> files;
  for (std::size_t a = 0, b; a < joined.size(); a = b + 1) {
    b = joined.find('\n', a);
    files.push_back(joined.substr(a, b - a));
  }
  std::vector<std::string> reasons;
  for (auto it = files.rbegin(); it != files.rend(); ++it) {
    try {
      const CheckpointInfo info = verify_checkpoint(*it, comm);
      check_case(*it, info, config, comm);
      if (skipped) skipped->insert(skipped->end(), reasons.begin(), reasons.end());
      return *it;
    } catch (const std::runtime_error& e) {
      reasons.push_back(e.what());
    }
  }
  // Why the newest was refused (the others usually share the reason) is what the user needs to act on.
  throw std::runtime_error(dir + ": no valid checkpoint (ckpt-<step>.h5) to restart from" +
                           (files.empty() ? std::string(" (none found)")
                                          : " (" + std::to_string(files.size()) + " invalid; the newest: " + reasons.front() + ")"));
}

}  // namespace sandshot::io
