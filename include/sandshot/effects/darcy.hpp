#pragma once
// Two-way air drag: the compressed air solved through the particles' porosity on a coarse grid
// (`effects.air_drag.field.kind: darcy`, cases/README.md "Air drag").
//
// The gas is quasi-steady and incompressible, its inertia and its own viscous stresses neglected: in every
// cell the pressure gradient balances the drag of the grains at rest, which is the Di Felice law of the
// particle force itself, so gas and grains exchange one and the same force:
//   -grad p = R(eps, |q|) q,   R = R_open + n_p F_DF(|q| / eps) / (eps |q|),   div q = inflow,
// q the superficial gas velocity, n_p = (1 - eps) / V_grain the grains per volume, R_open = 12 mu / h^2 the
// resistance of an empty cell (a slit of the cell's width h; it only sets the pressure level of the empty
// chamber). Finite volumes on square cells, face resistance the mean of its two cells' (resistances in
// series), Picard iterations for the |q|-dependence. A grain at rest in a cell feels
//   F = F_DF(u - v, R, eps) - V grad p,   u = q / eps,
// whose sum over the cell's grains is -grad p V_cell minus the empty-cell part (momentum balance).
// 3-D: the field is the same at every z (depth-averaged porosity, as the jet field's slot is infinitely long).
// 2-D: a disc's area fraction phi2 is read as the sphere packing phi3 = 2 / sqrt(pi sqrt 3) phi2^1.5 (equal
// for hexagonal packings: 0.9069 -> 0.7405) and the grains as spheres; the force gets the disc's 1.5 mass
// factor as the prescribed-field drag does.
#include <sandshot/core/particles.hpp>
#include <sandshot/core/vec.hpp>
#include <sandshot/io/config.hpp>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <mpi.h>

#include <cstddef>
#include <vector>

namespace sandshot::effects {

class DarcyGas {
 public:
  // The domain gives the slice's depth in 3-D (the cells' thickness) and the periodic axes (a particle
  // drifted past a periodic side before the next rebuild is read at its image).
  DarcyGas(io::AirDragConfig config, const io::DomainConfig& domain, int dimension, MPI_Comm comm);

  // The engine's body force: re-solves the gas when update_interval has passed, then adds each local
  // particle's force. Collective over comm (the porosity is summed over the ranks).
  void apply(ParticleStore& p, std::size_t n_local, double time);
  // Porosity from the local particles (summed over the ranks) and a fresh solve.
  void update(const ParticleStore& p, std::size_t n_local, double time);
  Vec3 force(const Vec3& x, const Vec3& v, double radius) const;  // N, with the 2-D mass factor

  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int cell_of(const Vec3& x) const;  // -1 outside the grid
  double pressure(int cell) const { return pressure_[static_cast<std::size_t>(cell)]; }  // Pa above the vents'
  double porosity(int cell) const { return porosity_[static_cast<std::size_t>(cell)]; }
  double resistance(int cell) const { return resistance_[static_cast<std::size_t>(cell)]; }  // Pa s / m^2
  Vec3 superficial_velocity(int cell) const { return q_[static_cast<std::size_t>(cell)]; }    // m/s
  Vec3 pressure_gradient(int cell) const { return -resistance(cell) * superficial_velocity(cell); }
  double inlet_pressure() const;                     // Pa, mean over the inlet cells at the last solve
  double inflow() const { return inflow_; }          // m^2/s per unit depth at the last solve
  double vent_outflow() const { return vent_out_; }  // m^2/s per unit depth leaving through the vents
  double open_resistance() const { return r_open_; }
  double cell_volume() const { return cell_volume_; }
  int iterations() const { return iterations_; }      // Picard iterations of the last solve

 private:
  enum class Kind : unsigned char { open, vent, solid };
  void solve(double inflow_per_depth);
  void cell_resistances();
  void cell_velocities(const std::vector<double>& face_flux_x, const std::vector<double>& face_flux_y);

  io::AirDragConfig cfg_;
  io::DomainConfig domain_;
  int dimension_ = 3;
  MPI_Comm comm_;
  double factor_ = 1.0;
  double h_ = 0, cell_volume_ = 0, r_open_ = 0;
  int nx_ = 0, ny_ = 0;
  std::vector<Kind> kind_;
  std::vector<char> inlet_;
  int inlet_cells_ = 0;
  std::vector<double> grain_volume_, porosity_, resistance_, pressure_;  // grain_volume_ 0: no grains
  std::vector<Vec3> q_;
  double inflow_ = 0, vent_out_ = 0;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_;
  bool pattern_analysed_ = false;
  double next_update_ = -1.0;
  bool solved_ = false;
  int iterations_ = 0;
};

}  // namespace sandshot::effects
