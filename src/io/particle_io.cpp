#include <sandshot/io/particle_io.hpp>

#include "h5_rows.hpp"

#include <stdexcept>
#include <vector>

namespace sandshot::io {

void write_particles_h5(const std::string& path, const ParticleStore& p, double time, long step, MPI_Comm comm) {
  using namespace h5;
  int me = 0;
  MPI_Comm_rank(comm, &me);
  const auto n = static_cast<unsigned long long>(p.n_local);
  unsigned long long offset = 0, total = 0;
  MPI_Exscan(&n, &offset, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
  if (me == 0) offset = 0;
  MPI_Allreduce(&n, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);

  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL);
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose);
  if (!file.ok()) throw std::runtime_error(path + ": cannot create HDF5 file");
  write_attr(file.get(), "time", H5T_NATIVE_DOUBLE, &time);
  const std::int64_t s = step;
  write_attr(file.get(), "step", H5T_NATIVE_INT64, &s);
  Handle group(H5Gcreate2(file.get(), "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  const std::size_t nl = p.n_local;
  write_field(group.get(), "x", p.x, nl, total, offset, comm);
  write_field(group.get(), "v", p.v, nl, total, offset, comm);
  write_field(group.get(), "omega", p.omega, nl, total, offset, comm);
  write_field(group.get(), "force", p.force, nl, total, offset, comm);
  write_field(group.get(), "torque", p.torque, nl, total, offset, comm);
  write_field(group.get(), "radius", p.radius, nl, total, offset, comm);
  write_field(group.get(), "mass", p.mass, nl, total, offset, comm);
  write_field(group.get(), "inertia", p.inertia, nl, total, offset, comm);
  write_field(group.get(), "id", p.gid, nl, total, offset, comm);
  write_field(group.get(), "material", p.material, nl, total, offset, comm);
  write_field(group.get(), "rank", std::vector<std::int32_t>(nl, me), nl, total, offset, comm);
}

}  // namespace sandshot::io
