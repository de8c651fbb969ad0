#pragma once
// Particle fields to HDF5 with parallel HDF5 (MPI-IO): one dataset per field of global size, each
// rank writing its hyperslab at its exclusive-scan offset, collectively. Used for final.h5 and the
// snapshots.
#include <sandshot/core/particles.hpp>
#include <sandshot/io/contact_network.hpp>

#include <mpi.h>

#include <string>
#include <vector>

namespace sandshot::io {

// Write the local particles of every rank into FILE under group "/particles" (collective).
// Datasets: those of a checkpoint's /particles group, by the same names (io/checkpoint.hpp: one per
// in_checkpoint field of the field table, core/fields.hpp: x, v, omega, force, torque: N x 3; radius,
// mass, inertia: N; gid, int64; material, int32), plus rank (int32: the owning rank) and vertex (int64
// 0..N-1: the row index, the connectivity of the XDMF Polyvertex cells). Each dataset has string
// attributes "unit" and "description" (from the field table).
// Attributes on the file: time (s), step, case_text (the resolved case), sandshot_version and
// format_version (io::kCheckpointFormatVersion, shared with the checkpoints' particle group).
// With `contacts` (each rank's share of a contact network) the file also gets the group /contacts
// (layout in io/contact_network.hpp).
void write_particles_h5(const std::string& path, const ParticleStore& p, double time, long step,
                        const std::string& case_text, MPI_Comm comm, const std::vector<ContactPair>* contacts = nullptr);

}  // namespace sandshot::io
