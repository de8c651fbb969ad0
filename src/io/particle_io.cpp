#include <sandshot/io/particle_io.hpp>

#include <hdf5.h>

#include <stdexcept>
#include <vector>

namespace sandshot::io {
namespace {

void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("HDF5: " + what + " failed");
}

template <class T>
hid_t h5_type();
template <>
hid_t h5_type<double>() { return H5T_NATIVE_DOUBLE; }
template <>
hid_t h5_type<std::int64_t>() { return H5T_NATIVE_INT64; }
template <>
hid_t h5_type<std::int32_t>() { return H5T_NATIVE_INT32; }

template <class T>
void write_dataset(hid_t group, const char* name, const std::vector<T>& local, hsize_t columns, hsize_t global_rows,
                   hsize_t offset) {
  const hsize_t gdims[2] = {global_rows, columns};
  const int rank = columns == 1 ? 1 : 2;
  const hid_t file_space = H5Screate_simple(rank, gdims, nullptr);
  const hid_t dset = H5Dcreate2(group, name, h5_type<T>(), file_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (dset < 0) throw std::runtime_error(std::string("HDF5: cannot create dataset ") + name);
  const hsize_t rows = local.size() / columns;
  const hsize_t start[2] = {offset, 0}, count[2] = {rows, columns};
  check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr), "select hyperslab");
  const hid_t mem_space = H5Screate_simple(rank, count, nullptr);
  if (rows == 0) {
    H5Sselect_none(file_space);
    H5Sselect_none(mem_space);
  }
  const hid_t xfer = H5Pcreate(H5P_DATASET_XFER);
  H5Pset_dxpl_mpio(xfer, H5FD_MPIO_COLLECTIVE);
  check(H5Dwrite(dset, h5_type<T>(), mem_space, file_space, xfer, local.data()), std::string("write ") + name);
  H5Pclose(xfer);
  H5Sclose(mem_space);
  H5Sclose(file_space);
  H5Dclose(dset);
}

std::vector<double> flatten(const std::vector<Vec3>& v, std::size_t n) {
  std::vector<double> out(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) out[3 * i + static_cast<std::size_t>(d)] = v[i][d];
  return out;
}

void write_attribute(hid_t obj, const char* name, hid_t type, const void* value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  check(H5Awrite(attr, type, value), std::string("attribute ") + name);
  H5Aclose(attr);
  H5Sclose(space);
}

}  // namespace

void write_particles_h5(const std::string& path, const ParticleStore& p, double time, long step, MPI_Comm comm) {
  int me = 0;
  MPI_Comm_rank(comm, &me);
  const auto n = static_cast<unsigned long long>(p.n_local);
  unsigned long long offset = 0, total = 0;
  MPI_Exscan(&n, &offset, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
  if (me == 0) offset = 0;
  MPI_Allreduce(&n, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);

  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fapl_mpio(fapl, comm, MPI_INFO_NULL);
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  H5Pclose(fapl);
  if (file < 0) throw std::runtime_error(path + ": cannot create HDF5 file");
  write_attribute(file, "time", H5T_NATIVE_DOUBLE, &time);
  const std::int64_t s = step;
  write_attribute(file, "step", H5T_NATIVE_INT64, &s);
  const hid_t group = H5Gcreate2(file, "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  const std::size_t nl = p.n_local;
  write_dataset(group, "x", flatten(p.x, nl), 3, total, offset);
  write_dataset(group, "v", flatten(p.v, nl), 3, total, offset);
  write_dataset(group, "omega", flatten(p.omega, nl), 3, total, offset);
  write_dataset(group, "force", flatten(p.force, nl), 3, total, offset);
  write_dataset(group, "torque", flatten(p.torque, nl), 3, total, offset);
  write_dataset(group, "radius", std::vector<double>(p.radius.begin(), p.radius.begin() + static_cast<std::ptrdiff_t>(nl)), 1, total, offset);
  write_dataset(group, "mass", std::vector<double>(p.mass.begin(), p.mass.begin() + static_cast<std::ptrdiff_t>(nl)), 1, total, offset);
  write_dataset(group, "inertia", std::vector<double>(p.inertia.begin(), p.inertia.begin() + static_cast<std::ptrdiff_t>(nl)), 1, total, offset);
  write_dataset(group, "id", std::vector<std::int64_t>(p.gid.begin(), p.gid.begin() + static_cast<std::ptrdiff_t>(nl)), 1, total, offset);
  write_dataset(group, "material", std::vector<std::int32_t>(p.material.begin(), p.material.begin() + static_cast<std::ptrdiff_t>(nl)), 1, total, offset);
  write_dataset(group, "rank", std::vector<std::int32_t>(nl, me), 1, total, offset);
  H5Gclose(group);
  H5Fclose(file);
}

}  // namespace sandshot::io
