// The capture environment's geometry, one definition for every module: the
// table the parts rest on (the scene's Bullet world) and the tracked hand's
// collision geometry (the scene's finger contacts and the plan's grasp
// analysis, server/analysis/assembly_plan.cc). Defaults are the capture
// setup's; an assembly model carries its own copy (PhysicsAssemblyModel).
#pragma once

namespace democap {

struct TableGeometry {
  // Top face at y = 0, centred on the world origin.
  double width_m = 1.2;  // along x
  double depth_m = 0.8;  // along z
  double thickness_m = 0.05;
  double friction = 0.8;
  // A floor this far below the table top catches what falls off.
  double floor_depth_m = 0.75;
};

struct HandCollisionGeometry {
  // Bones are capsules between their joints, radius half the bone width but
  // at least min_bone_radius_m.
  double min_bone_radius_m = 0.004;
  // The palm is a box palm_width_m (x) x 2 palm_half_thickness_m (y) x
  // palm_length_m (z) about the palm pose; a hand sample's own palm width
  // counts when it is over min_palm_width_m.
  double default_palm_width_m = 0.085;
  double min_palm_width_m = 0.02;
  double palm_half_thickness_m = 0.012;
  double palm_length_m = 0.09;

  double PalmWidth(double sample_palm_width_m) const {
    return sample_palm_width_m > min_palm_width_m ? sample_palm_width_m : default_palm_width_m;
  }
  double BoneRadius(double bone_width_m) const {
    return bone_width_m / 2 > min_bone_radius_m ? bone_width_m / 2 : min_bone_radius_m;
  }
};

struct Environment {
  TableGeometry table;
  HandCollisionGeometry hand;
};

}  // namespace democap
