#include <sandshot/io/particle_io.hpp>
#include <sandshot/io/snapshot.hpp>

#include "h5_rows.hpp"

#include <hdf5.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string_view>
#include <vector>

namespace sandshot::io {
namespace {

namespace fs = std::filesystem;

// Time, particle count and contact count (-1: none) of an existing snapshot (rank 0, serial HDF5);
// false if unreadable.
bool probe(const std::string& path, double& time, unsigned long long& n, long long& contacts) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return false;
  bool ok = false;
  const hid_t a = H5Aopen(f, "time", H5P_DEFAULT);
  if (a >= 0) {
    ok = H5Aread(a, H5T_NATIVE_DOUBLE, &time) >= 0;
    H5Aclose(a);
  }
  const auto rows = [&](const char* dataset, hsize_t& out) {
    const hid_t d = H5Dopen2(f, dataset, H5P_DEFAULT);
    if (d < 0) return false;
    const hid_t s = H5Dget_space(d);
    hsize_t dims[2] = {0, 0};
    const bool good = H5Sget_simple_extent_dims(s, dims, nullptr) >= 1;
    out = dims[0];
    H5Sclose(s);
    H5Dclose(d);
    return good;
  };
  hsize_t np = 0, nc = 0;
  ok = ok && rows("particles/x", np);
  n = np;
  contacts = H5Lexists(f, "contacts", H5P_DEFAULT) > 0 && rows("contacts/overlap", nc) ? static_cast<long long>(nc) : -1;
  H5Fclose(f);
  return ok;
}

void data_item(std::ostringstream& o, const std::string& file, const char* group, unsigned long long rows, const char* dataset,
               int cols, const char* type, int precision) {
  o << "          <DataItem Dimensions=\"" << rows;
  if (cols > 1) o << ' ' << cols;
  o << "\" NumberType=\"" << type << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << file << ":/" << group << '/'
    << dataset << "</DataItem>\n";
}

struct AttributeItem {
  const char* name;
  const char* dataset;
  int cols;
  const char* type;
  int precision;
};

void attributes(std::ostringstream& o, const std::string& file, const char* group, unsigned long long rows, const char* center,
                const std::vector<AttributeItem>& items) {
  for (const AttributeItem& a : items) {
    o << "        <Attribute Name=\"" << a.name << "\" AttributeType=\"" << (a.cols == 3 ? "Vector" : "Scalar")
      << "\" Center=\"" << center << "\">\n";
    data_item(o, file, group, rows, a.dataset, a.cols, a.type, a.precision);
    o << "        </Attribute>\n";
  }
}

// The particles' point arrays: every in_snapshot field of the field table but x (the geometry), named as its
// dataset, then the owning rank.
const std::vector<AttributeItem>& particle_arrays() {
  static const std::vector<AttributeItem> items = [] {
    std::vector<AttributeItem> out;
#define SANDSHOT_SNAPSHOT_ARRAY(type, name, unit, phases, meaning)                                                \
  if constexpr (has_phase(phases, in_snapshot))                                                                 \
    if (std::string_view(#name) != "x")                                                                         \
      out.push_back({#name, #name, static_cast<int>(h5::Elem<type>::cols), h5::Elem<type>::cls == H5T_FLOAT ? "Float" : "Int", \
                     static_cast<int>(sizeof(h5::Elem<type>::scalar))});
    SANDSHOT_PARTICLE_FIELDS(SANDSHOT_SNAPSHOT_ARRAY)
#undef SANDSHOT_SNAPSHOT_ARRAY
    out.push_back({"rank", "rank", 1, "Int", 4});
    return out;
  }();
  return items;
}

void walls_xdmf(std::ostringstream& o, const WallMesh& m) {
  const auto points = [&](const std::vector<std::size_t>& used) {
    o << "          <Geometry GeometryType=\"XYZ\">\n            <DataItem Dimensions=\"" << used.size()
      << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">";
    for (std::size_t k : used) o << ' ' << m.points[k].x() << ' ' << m.points[k].y() << ' ' << m.points[k].z();
    o << "</DataItem>\n          </Geometry>\n";
  };
  // Each sub-grid gets its own point list (its connectivity renumbered), as XDMF grids do not share points.
  const auto grid = [&](const char* name, const char* topology, std::size_t per, const auto& cells) {
    if (cells.empty()) return;
    std::vector<std::size_t> used, index(m.points.size(), static_cast<std::size_t>(-1));
    for (const auto& c : cells)
      for (std::size_t k : c)
        if (index[k] == static_cast<std::size_t>(-1)) index[k] = used.size(), used.push_back(k);
    o << "        <Grid Name=\"" << name << "\" GridType=\"Uniform\">\n          <Topology TopologyType=\"" << topology
      << "\" NumberOfElements=\"" << cells.size() << "\" NodesPerElement=\"" << per << "\">\n            <DataItem Dimensions=\""
      << cells.size() << ' ' << per << "\" NumberType=\"Int\" Format=\"XML\">";
    for (const auto& c : cells)
      for (std::size_t k : c) o << ' ' << index[k];
    o << "</DataItem>\n          </Topology>\n";
    points(used);
    o << "        </Grid>\n";
  };
  grid("wall-segments", "Polyline", 2, m.segments);
  grid("wall-faces", "Triangle", 3, m.triangles);
}

}  // namespace

WallMesh wall_mesh(const std::vector<geometry::Wall>& walls, double time, const Vec3& lo, const Vec3& hi, int dimension) {
  WallMesh m;
  const auto add = [&](const Vec3& p) {
    m.points.push_back(p);
    return m.points.size() - 1;
  };
  const Vec3 centre = 0.5 * (lo + hi);
  const double half = 0.5 * (hi - lo).norm();
  for (const auto& w : walls) {
    if (!w.active(time)) continue;
    const Vec3 d = w.displacement(time);
    for (const auto& p : w.primitives) {
      switch (p.kind) {
        case geometry::PrimitiveKind::segment:
          m.segments.push_back({add(p.vertices[0] + d), add(p.vertices[1] + d)});
          break;
        case geometry::PrimitiveKind::triangle:
        case geometry::PrimitiveKind::polygon: {
          const std::size_t first = add(p.vertices[0] + d);
          std::size_t prev = add(p.vertices[1] + d);
          for (std::size_t k = 2; k < p.vertices.size(); ++k) {
            const std::size_t next = add(p.vertices[k] + d);
            m.triangles.push_back({first, prev, next});
            prev = next;
          }
          break;
        }
        case geometry::PrimitiveKind::plane: {
          // The plane's point nearest the domain centre, and two directions in the plane.
          const Vec3 n = p.normal;
          const Vec3 q = centre - (centre - (p.vertices[0] + d)).dot(n) * n;
          if (dimension == 2) {
            const Vec3 t(-n.y(), n.x(), 0.0);
            m.segments.push_back({add(q - half * t), add(q + half * t)});
          } else {
            const Vec3 a = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
            const Vec3 b = n.cross(a);
            const std::size_t c0 = add(q - half * a - half * b), c1 = add(q + half * a - half * b),
                              c2 = add(q + half * a + half * b), c3 = add(q - half * a + half * b);
            m.triangles.push_back({c0, c1, c2});
            m.triangles.push_back({c0, c2, c3});
          }
          break;
        }
      }
    }
  }
  return m;
}

std::string xdmf_text(const std::vector<SnapshotEntry>& entries, const WallGeometry* walls) {
  std::ostringstream o;
  o.precision(17);
  o << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n  <Domain>\n"
    << "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& e : entries) {
    // One vertex cell per particle: the Xdmf3 readers make no cells from a Polyvertex without connectivity.
    o << "      <Grid Name=\"step-" << e.step << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << e.time << "\"/>\n"
      << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << e.particles << "\" NodesPerElement=\"1\">\n";
    data_item(o, e.file, "particles", e.particles, "vertex", 1, "Int", 8);
    o << "        </Topology>\n        <Geometry GeometryType=\"XYZ\">\n";
    data_item(o, e.file, "particles", e.particles, "x", 3, "Float", 8);
    o << "        </Geometry>\n";
    attributes(o, e.file, "particles", e.particles, "Node", particle_arrays());
    o << "      </Grid>\n";
  }
  o << "    </Grid>\n";
  if (walls && !walls->walls.empty()) {
    o << "    <Grid Name=\"walls\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (const auto& e : entries) {
      o << "      <Grid Name=\"walls-step-" << e.step << "\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
        << "        <Time Value=\"" << e.time << "\"/>\n";
      walls_xdmf(o, wall_mesh(walls->walls, e.time, walls->lo, walls->hi, walls->dimension));
      o << "      </Grid>\n";
    }
    o << "    </Grid>\n";
  }
  const bool any_contacts = std::any_of(entries.begin(), entries.end(), [](const SnapshotEntry& e) { return e.contacts > 0; });
  if (any_contacts) {
    // Force chains: a line between the two centres of every touching pair; an empty network has no grid
    // (the readers refuse zero-sized data items).
    o << "    <Grid Name=\"contacts\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (const auto& e : entries) {
      if (e.contacts <= 0) continue;
      const auto m = static_cast<unsigned long long>(e.contacts);
      o << "      <Grid Name=\"contacts-step-" << e.step << "\" GridType=\"Uniform\">\n"
        << "        <Time Value=\"" << e.time << "\"/>\n"
        << "        <Topology TopologyType=\"Polyline\" NumberOfElements=\"" << m << "\" NodesPerElement=\"2\">\n";
      data_item(o, e.file, "contacts", m, "connectivity", 2, "Int", 8);
      o << "        </Topology>\n        <Geometry GeometryType=\"XYZ\">\n";
      data_item(o, e.file, "contacts", 2 * m, "ends", 3, "Float", 8);
      o << "        </Geometry>\n";
      attributes(o, e.file, "contacts", m, "Cell",
                 {{"force_normal", "force_normal", 1, "Float", 8}, {"force_tangential", "force_tangential", 3, "Float", 8},
                  {"normal", "normal", 3, "Float", 8}, {"overlap", "overlap", 1, "Float", 8}, {"point", "point", 3, "Float", 8},
                  {"id_i", "id_i", 1, "Int", 8}, {"id_j", "id_j", 1, "Int", 8}});
      o << "      </Grid>\n";
    }
    o << "    </Grid>\n";
  }
  o << "  </Domain>\n</Xdmf>\n";
  return o.str();
}

SnapshotSeries::SnapshotSeries(std::string out_dir, MPI_Comm comm, long from_step) : out_dir_(std::move(out_dir)), comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  if (rank_ == 0) {
    fs::create_directories(fs::path(out_dir_) / "snapshots");
    if (from_step >= 0) {  // restart: keep the earlier snapshots of this output folder
      static const std::regex re(R"(snap-([0-9]+)\.h5)");
      std::error_code ec;
      for (const auto& f : fs::directory_iterator(fs::path(out_dir_) / "snapshots", ec)) {
        std::smatch m;
        const std::string name = f.path().filename().string();
        if (!std::regex_match(name, m, re)) continue;
        SnapshotEntry e;
        e.step = std::stol(m[1].str());
        e.file = "snapshots/" + name;
        if (e.step <= from_step && probe(f.path().string(), e.time, e.particles, e.contacts)) entries_.push_back(e);
      }
      std::sort(entries_.begin(), entries_.end(), [](const SnapshotEntry& a, const SnapshotEntry& b) { return a.step < b.step; });
    }
  }
  MPI_Barrier(comm_);
}

void SnapshotSeries::write(const ParticleStore& p, double time, long step, const std::vector<ContactPair>* contacts) {
  SnapshotEntry e;
  e.step = step;
  e.time = time;
  e.file = "snapshots/snap-" + std::to_string(step) + ".h5";
  const auto n = static_cast<unsigned long long>(p.n_local);
  MPI_Allreduce(&n, &e.particles, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm_);
  if (contacts) {
    const auto m = static_cast<unsigned long long>(contacts->size());
    unsigned long long total = 0;
    MPI_Allreduce(&m, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm_);
    e.contacts = static_cast<long long>(total);
  }
  write_particles_h5((fs::path(out_dir_) / e.file).string(), p, time, step, case_text_, comm_, contacts);
  entries_.erase(std::remove_if(entries_.begin(), entries_.end(), [&](const SnapshotEntry& x) { return x.step >= step; }),
                 entries_.end());
  entries_.push_back(e);
  if (rank_ == 0) write_xdmf();
}

void SnapshotSeries::write_xdmf() const {
  const fs::path final_path = fs::path(out_dir_) / "snapshots.xdmf";
  const fs::path tmp = final_path.string() + ".tmp";
  {
    std::ofstream f(tmp);
    f << xdmf_text(entries_, &walls_);
  }
  std::error_code ec;
  fs::rename(tmp, final_path, ec);
}

}  // namespace sandshot::io
