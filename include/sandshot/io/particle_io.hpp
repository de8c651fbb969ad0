#pragma once
// Particle fields to HDF5 with parallel HDF5 (MPI-IO): one dataset per field of global size, each
// rank writing its hyperslab at its exclusive-scan offset, collectively. Used for final.h5.
#include <sandshot/core/particles.hpp>

#include <mpi.h>

#include <string>

namespace sandshot::io {

// Write the local particles of every rank into FILE under group "/particles" (collective).
// Datasets: x, v, omega, force, torque (N x 3), radius, mass, inertia (N), id (N, int64),
// material (N, int32), rank (N, int32: the owning rank). Attributes on the file: time, step.
void write_particles_h5(const std::string& path, const ParticleStore& p, double time, long step, MPI_Comm comm);

}  // namespace sandshot::io
