#include <sandshot/io/checkpoint.hpp>
#include <sandshot/io/particle_io.hpp>

#include "h5_rows.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <vector>

namespace sandshot::io {
namespace {

using namespace h5;

struct RowRange {
  unsigned long long offset = 0, total = 0;
};

RowRange rows_of(std::size_t n_mine, MPI_Comm comm) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  const auto n = static_cast<unsigned long long>(n_mine);
  RowRange r;
  MPI_Exscan(&n, &r.offset, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
  if (me == 0) r.offset = 0;
  MPI_Allreduce(&n, &r.total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
  return r;
}

void write_contacts(hid_t file, std::vector<ContactPair> pairs, MPI_Comm comm) {
  // Sorted by ids, so that a rank's rows do not depend on its list order.
  std::sort(pairs.begin(), pairs.end(),
            [](const ContactPair& a, const ContactPair& b) { return a.id_i != b.id_i ? a.id_i < b.id_i : a.id_j < b.id_j; });
  const std::size_t m = pairs.size();
  const RowRange r = rows_of(m, comm);
  Handle g(H5Gcreate2(file, "contacts", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.ok()) throw std::runtime_error("HDF5: cannot create group /contacts");
  write_attr(g.get(), "count", H5T_NATIVE_UINT64, &r.total);
  std::vector<GlobalId> id_i(m), id_j(m), conn(2 * m);
  std::vector<Vec3> point(m), normal(m), ft(m), ends(2 * m);
  std::vector<double> fn(m), overlap(m);
  for (std::size_t k = 0; k < m; ++k) {
    const auto& c = pairs[k];
    id_i[k] = c.id_i;
    id_j[k] = c.id_j;
    point[k] = c.point;
    normal[k] = c.normal;
    fn[k] = c.force_normal;
    ft[k] = c.force_tangential;
    overlap[k] = c.overlap;
    ends[2 * k] = c.x_i;
    ends[2 * k + 1] = c.x_j;
    conn[2 * k] = static_cast<GlobalId>(2 * (r.offset + k));
    conn[2 * k + 1] = static_cast<GlobalId>(2 * (r.offset + k) + 1);
  }
  const hid_t gid = g.get();
  write_field(gid, "id_i", id_i, m, r.total, r.offset, comm, "1", "global id of particle i (the smaller id)");
  write_field(gid, "id_j", id_j, m, r.total, r.offset, comm, "1", "global id of particle j");
  write_field(gid, "point", point, m, r.total, r.offset, comm, "m", "contact point: middle of the overlap on the line of centres");
  write_field(gid, "normal", normal, m, r.total, r.offset, comm, "1", "unit normal from j to i");
  write_field(gid, "force_normal", fn, m, r.total, r.offset, comm, "N",
              "force on i along the normal, > 0 pushes i away from j (net of cohesion)");
  write_field(gid, "force_tangential", ft, m, r.total, r.offset, comm, "N", "tangential force on i (j gets minus it)");
  write_field(gid, "overlap", overlap, m, r.total, r.offset, comm, "m", "R_i + R_j - |x_i - x_j|");
  write_field(gid, "ends", ends, 2 * m, 2 * r.total, 2 * r.offset, comm, "m",
              "centres of pair k in rows 2k (i) and 2k+1 (j, the image next to i across a periodic seam)");
  write_rows(gid, "connectivity", conn.data(), m, 2, r.total, r.offset, H5T_NATIVE_INT64, comm, "1",
             "rows of ends of each pair: the XDMF Polyline cells");
}

}  // namespace

void write_particles_h5(const std::string& path, const ParticleStore& p, double time, long step, const std::string& case_text,
                        MPI_Comm comm, const std::vector<ContactPair>* contacts) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  const std::size_t nl = p.n_local;
  const RowRange r = rows_of(nl, comm);

  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL);
  H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST);  // dense attributes (long case text)
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  H5Pset_attr_phase_change(fcpl.get(), 0, 0);
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose);
  if (!file.ok()) throw std::runtime_error(path + ": cannot create HDF5 file");
  write_attr(file.get(), "time", H5T_NATIVE_DOUBLE, &time);
  const std::int64_t s = step;
  write_attr(file.get(), "step", H5T_NATIVE_INT64, &s);
  const int version = kCheckpointFormatVersion;
  write_attr(file.get(), "format_version", H5T_NATIVE_INT, &version);
  write_string_attr(file.get(), "sandshot_version", SANDSHOT_VERSION);
  write_string_attr(file.get(), "case_text", case_text);
  Handle group(H5Gcreate2(file.get(), "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  // The checkpoint's particle datasets, by the same names, with their units and meanings.
#define SANDSHOT_PARTICLE_FILE_FIELD(type, name, unit, phases, meaning) \
  if constexpr (has_phase(phases, in_checkpoint)) write_field(group.get(), #name, p.name, nl, r.total, r.offset, comm, unit, meaning);
  SANDSHOT_PARTICLE_FIELDS(SANDSHOT_PARTICLE_FILE_FIELD)
#undef SANDSHOT_PARTICLE_FILE_FIELD
  write_field(group.get(), "rank", std::vector<std::int32_t>(nl, me), nl, r.total, r.offset, comm, "1",
              "rank that owned the particle when the file was written");
  std::vector<std::int64_t> vertex(nl);
  std::iota(vertex.begin(), vertex.end(), static_cast<std::int64_t>(r.offset));
  write_field(group.get(), "vertex", vertex, nl, r.total, r.offset, comm, "1",
              "row index: connectivity of the XDMF Polyvertex cells (one vertex cell per particle)");
  if (contacts) write_contacts(file.get(), *contacts, comm);
}

}  // namespace sandshot::io
