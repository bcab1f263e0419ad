// Non-geometric errors of the virtual prototype (issue 12; docs/nongeometric.md): what the
// 44 geometric errors cannot describe. Each effect is off unless its section is named in
// the JSON file (format "pdcal-nongeometric", version 1):
//  - gravity: the platform's weight (mass, centre of mass in {O2}) through the limbs'
//    compliance along each actuator: the generalized force of gravity on X' mapped to
//    actuator forces by the inverse transposed Jacobian (f = J_q^-T J_com^T m g), each
//    actuator yielding by c_i f_i; configuration dependent through the Jacobians;
//  - lead_screw: per actuator, the cumulative pitch error (a slope, mm per m of travel from
//    the stroke's lower end) plus a periodic error (amplitude, period, phase), as ISO 230-2
//    describes positioning errors of a linear axis;
//  - backlash: per actuator, lost motion b: the carriage stops b/2 short of the command in
//    the direction it approached from (the direction of the last move, set by the run order);
//  - thermal: the rails and screws grow with a temperature rising over the campaign,
//    dT(t) = rise (1 - exp(-t / tau)), t the campaign's clock (SimulationOptions::
//    seconds_per_config; the file's minutes_per_configuration is its default); the travel
//    from the stroke's lower end scales by (1 + alpha dT);
//  - quantisation: the servo settles at the encoder count nearest the command.
// The actuator's position: the encoder's count -> + lead-screw error -> + thermal growth ->
// - backlash -> + compliance under gravity; the exact forward kinematics of the machine with
// its geometric errors takes it from there.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pdcal/kinematics.hpp"
#include "pdcal/mechanism.hpp"

namespace pdcal {

// The parameters (engine units: mm, rad, s, N). Each effect has an `on` flag.
struct NonGeometric {
  struct Gravity {
    bool on = false;
    double mass_kg = 0;
    Vec3 com_mm = Vec3::Zero();                      // centre of mass in {O2}
    Vec3 gravity_m_per_s2 = Vec3(0, 0, -9.80665);    // in the base frame {O1}
    std::array<double, 5> compliance_mm_per_N{};     // per actuator (limb and joints lumped)
  } gravity;
  struct LeadScrew {
    bool on = false;
    std::array<double, 5> pitch_error_mm_per_m{};    // cumulative: error = slope x travel
    std::array<double, 5> periodic_amplitude_mm{};
    std::array<double, 5> period_mm{{5, 5, 5, 5, 5}};
    std::array<double, 5> phase_rad{};
  } lead_screw;
  struct Backlash {
    bool on = false;
    std::array<double, 5> lost_motion_mm{};
  } backlash;
  struct Thermal {
    bool on = false;
    double expansion_per_K = 11.5e-6;  // steel
    double rise_K = 0;                 // the asymptotic temperature rise
    double time_constant_s = 3600;
  } thermal;
  struct Quantisation {
    bool on = false;
    std::array<double, 5> resolution_mm{};
  } quantisation;
  // Scale of the random geometric errors a preset's machine has (random_errors(seed) x this,
  // used when no errors file is given); 1 for a plain effects file.
  double geometric_error_scale = 1;
  // The campaign clock's step for a machine of this file where the campaign sets none
  // (SimulationOptions::seconds_per_config); < 0: none (file key minutes_per_configuration).
  double seconds_per_config = -1;
  std::string source;  // file or preset name
  bool any() const { return gravity.on || lead_screw.on || backlash.on || thermal.on || quantisation.on; }
};

// The geometric errors of a simulated machine with these parameters and no errors file:
// random_errors(seed) x geometric_error_scale.
ErrorVector scaled_random_errors(const NonGeometric& n, unsigned seed);
// Parses a file's text; throws Error naming `source` and the key (unknown keys rejected).
NonGeometric nongeometric_from_json(const std::string& text, const std::string& source);
// A file path, or the name of a preset ("paper-experiment"); throws Error naming it.
NonGeometric read_nongeometric(const std::string& path_or_preset);
// The presets: names and their JSON text (the same as data/nongeometric/<name>.json).
const std::vector<std::string>& nongeometric_presets();
std::string nongeometric_preset_json(const std::string& name);
// The parameters as a file (format "pdcal-nongeometric", version 1; only the effects on).
std::string nongeometric_to_json(const NonGeometric& n);

// ---- the model ---------------------------------------------------------------------------
// The thermal temperature rise after t seconds.
double thermal_rise_K(const NonGeometric& n, double t_s);
// A lead screw's error at encoder position s, `travel` from the stroke's lower end: its pitch
// (scale) error in mm per m of travel and a periodic error amplitude sin(2 pi s / period + phase)
// (the reference's and a described machine's actuators; period > 0).
double lead_screw_error(double pitch_error_mm_per_m, double amplitude, double period, double phase_rad, double s,
                        double travel);
// The error of actuator i (0..4) at command q (mm), approach direction dir (+1: from below,
// -1: from above, 0: none, i.e. the mean), t seconds into the campaign: every actuator-level
// effect but gravity (encoder count, lead screw, thermal growth, backlash). Add it to the
// command to get the carriage's position. lo: the stroke's lower end (the reference).
double actuator_error_mm(const NonGeometric& n, int i, double q, int dir, double t_s, double lo);

// A machine with geometric and non-geometric errors, commanded in sequence: it remembers the
// last command of each actuator (the approach direction of the next move) and the clock.
class NonGeometricMachine {
 public:
  NonGeometricMachine(const Mechanism& m, const ErrorVector& e, StructuralModel model, const NonGeometric& n);
  // What one move did.
  struct Move {
    std::array<int, 5> approach{};   // +1 / -1 per actuator (0: no motion since the start)
    double time_s = 0;               // the campaign clock at the move
    Vec5 actuators = Vec5::Zero();   // where the carriages stand (incl. gravity)
    Vec6 X = Vec6::Zero();           // the pose of {O2} reached
  };
  // Moves to command q. approach: nullptr for the run order (the sign of q - last command;
  // an actuator that does not move keeps its last direction), or +1/-1 per actuator for a
  // move that pre-positions past q and approaches from that side. The move happens at the
  // clock (set_clock_s: the campaign's, which the caller keeps). Throws Error naming `what`
  // when the forward kinematics fails.
  // start: a pose of {O2} near the one reached (the forward kinematics' start; nullptr: home).
  Move move(const Vec5& q, const std::array<int, 5>* approach, const std::string& what, const Vec6* start = nullptr);
  // The actuators' deflection under gravity at the machine's pose X (mm, per actuator).
  Vec5 gravity_deflection(const Vec6& X) const;
  const Kinematics& kinematics() const { return kin_; }
  double clock_s() const { return clock_s_; }
  void set_clock_s(double t) { clock_s_ = t; }

 private:
  NonGeometric n_;
  Kinematics kin_;
  Nominal nom_;
  StructuralModel model_;
  Vec5 last_ = Vec5::Zero();
  std::array<int, 5> dir_{};
  double clock_s_ = 0;
};

}  // namespace pdcal
