// The MJCF-subset reader: for every task the engine-neutral model agrees with MuJoCo's own
// compiler (masses, centres of mass, inertia tensors, poses, joints, actuators, geoms), and
// anything outside the subset is an error naming file and line.
#include <cmath>
#include <memory>
#include <string>

#include <catch2/catch.hpp>

#include "message_of.hpp"

#include "bcpo/envs/task_model.hpp"
#include "bcpo/envs/task_spec.hpp"
#include "bcpo/error.hpp"

#ifdef BCPO_TEST_WITH_MUJOCO
#include "mujoco_reference.hpp"
#endif

namespace {

using bcpo::envs::GeomType;
using bcpo::envs::JointType;
using bcpo::envs::read_mjcf;
using bcpo::envs::TaskModel;
using Catch::Matchers::Contains;

// The error reading `xml` as model.xml gives (the check fails when there is none).
std::string error_of(const std::string& xml) {
  return bcpo::test::message_of<bcpo::Error>([&] { read_mjcf(xml, "model.xml"); });
}

// |a - b| <= tol * scale.
bool near(double a, double b, double scale, double tol = 1e-6) {
  return std::abs(a - b) <= tol * std::max(scale, 1e-12);
}

}  // namespace

#ifdef BCPO_TEST_WITH_MUJOCO
TEST_CASE("mjcf reader: every task's model equals MuJoCo's compiled model", "[envs][mjcf]") {
  for (const auto& e : bcpo::envs::embedded_mjcf()) {
    INFO(std::string(e.task));
    const TaskModel& model = bcpo::envs::task_model(e.task);
    const auto m = bcpo::test::mujoco_compile(e.task);
    mjData* d = mj_makeData(m.get());
    mj_forward(m.get(), d);

    CHECK(model.timestep == m->opt.timestep);
    for (int k = 0; k < 3; ++k)
      CHECK(model.gravity[k] == m->opt.gravity[k]);
    CHECK(model.contact == !(m->opt.disableflags & mjDSBL_CONTACT));
    REQUIRE(static_cast<int>(model.bodies.size()) == m->nbody);
    REQUIRE(model.nq == m->nq);
    REQUIRE(model.nv == m->nv);
    REQUIRE(static_cast<int>(model.joints.size()) == m->njnt);
    REQUIRE(static_cast<int>(model.geoms.size()) == m->ngeom);
    REQUIRE(static_cast<int>(model.actuators.size()) == m->nu);
    for (int i = 0; i < m->nq; ++i)
      CHECK(near(model.qpos0[static_cast<std::size_t>(i)], m->qpos0[i], 1.0, 1e-12));
    CHECK(near(model.total_mass(), mj_getTotalmass(m.get()), mj_getTotalmass(m.get())));

    for (int b = 0; b < m->nbody; ++b) {
      const auto& body = model.bodies[static_cast<std::size_t>(b)];
      INFO("body " << b << " " << body.name);
      CHECK(body.parent == (b == 0 ? -1 : m->body_parentid[b]));
      CHECK(near(body.mass, m->body_mass[b], m->body_mass[b]));
      // The centre of mass and the world pose at qpos0, to 1e-6 of the model's 1 m scale.
      for (int k = 0; k < 3; ++k) {
        CHECK(near(body.com[k], m->body_ipos[3 * b + k], 1.0));
        CHECK(near(body.world_pos[k], d->xpos[3 * b + k], 1.0));
      }
      // MuJoCo stores principal moments and their frame: rebuild the tensor in the body frame.
      const bcpo::envs::Mat3 r =
          bcpo::envs::quat_to_matrix({m->body_iquat[4 * b], m->body_iquat[4 * b + 1],
                                      m->body_iquat[4 * b + 2], m->body_iquat[4 * b + 3]});
      double scale = 0;
      for (int k = 0; k < 3; ++k)
        scale = std::max(scale, m->body_inertia[3 * b + k]);
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          double expected = 0;
          for (int k = 0; k < 3; ++k)
            expected += r[i][k] * m->body_inertia[3 * b + k] * r[j][k];
          INFO("inertia[" << i << "][" << j << "]");
          CHECK(near(body.inertia[i][j], expected, scale));
        }
      }
    }
    for (int j = 0; j < m->njnt; ++j) {
      const auto& joint = model.joints[static_cast<std::size_t>(j)];
      INFO("joint " << joint.name);
      CHECK(joint.body == m->jnt_bodyid[j]);
      CHECK(joint.qpos_address == m->jnt_qposadr[j]);
      CHECK(joint.dof_address == m->jnt_dofadr[j]);
      const int type = joint.type == JointType::free    ? mjJNT_FREE
                       : joint.type == JointType::slide ? mjJNT_SLIDE
                                                        : mjJNT_HINGE;
      CHECK(type == m->jnt_type[j]);
      CHECK(joint.range.has_value() == static_cast<bool>(m->jnt_limited[j]));
      if (joint.range) {
        CHECK(near(joint.range->low, m->jnt_range[2 * j], 1.0, 1e-12));
        CHECK(near(joint.range->high, m->jnt_range[2 * j + 1], 1.0, 1e-12));
      }
      for (int k = 0; k < 3; ++k) {
        CHECK(near(joint.pos[k], m->jnt_pos[3 * j + k], 1.0, 1e-12));
        CHECK(near(joint.axis[k], m->jnt_axis[3 * j + k], 1.0, 1e-12));
      }
      CHECK(joint.stiffness == m->jnt_stiffness[j]);
      const int dof = m->jnt_dofadr[j];
      CHECK(joint.damping == m->dof_damping[dof]);
      CHECK(joint.armature == m->dof_armature[dof]);
      if (joint.type != JointType::free)
        CHECK(near(joint.springref, m->qpos_spring[m->jnt_qposadr[j]], 1.0, 1e-12));
    }
    for (int g = 0; g < m->ngeom; ++g) {
      const auto& geom = model.geoms[static_cast<std::size_t>(g)];
      INFO("geom " << g << " " << geom.name);
      CHECK(geom.body == m->geom_bodyid[g]);
      CHECK(geom.friction == m->geom_friction[3 * g]);
      CHECK(geom.contype == m->geom_contype[g]);
      CHECK(geom.conaffinity == m->geom_conaffinity[g]);
      CHECK(geom.collides == (m->geom_contype[g] != 0 || m->geom_conaffinity[g] != 0));
      for (int k = 0; k < 3; ++k)
        CHECK(near(geom.pos[k], m->geom_pos[3 * g + k], 1.0, 1e-9));
      switch (geom.type) {
        case GeomType::plane:
          CHECK(m->geom_type[g] == mjGEOM_PLANE);
          break;
        case GeomType::sphere:
          CHECK(m->geom_type[g] == mjGEOM_SPHERE);
          CHECK(geom.radius == m->geom_size[3 * g]);
          break;
        case GeomType::box:
          CHECK(m->geom_type[g] == mjGEOM_BOX);
          for (int k = 0; k < 3; ++k)
            CHECK(geom.half_extents[k] == m->geom_size[3 * g + k]);
          break;
        case GeomType::capsule: {
          CHECK(m->geom_type[g] == mjGEOM_CAPSULE);
          CHECK(geom.radius == m->geom_size[3 * g]);
          CHECK(near(geom.half_length, m->geom_size[3 * g + 1], 1.0, 1e-12));
          // The capsule's axis (the frame's z axis) in the body frame, up to its sign.
          const auto mine = bcpo::envs::quat_to_matrix(geom.quat);
          const auto theirs =
              bcpo::envs::quat_to_matrix({m->geom_quat[4 * g], m->geom_quat[4 * g + 1],
                                          m->geom_quat[4 * g + 2], m->geom_quat[4 * g + 3]});
          double dot = 0;
          for (int k = 0; k < 3; ++k)
            dot += mine[k][2] * theirs[k][2];
          CHECK(near(std::abs(dot), 1.0, 1.0, 1e-9));
          break;
        }
      }
    }
    for (int a = 0; a < m->nu; ++a) {
      const auto& act = model.actuators[static_cast<std::size_t>(a)];
      INFO("actuator " << a);
      CHECK(act.joint == m->actuator_trnid[2 * a]);
      CHECK(act.gear == m->actuator_gear[6 * a]);
      CHECK(act.ctrlrange.low == m->actuator_ctrlrange[2 * a]);
      CHECK(act.ctrlrange.high == m->actuator_ctrlrange[2 * a + 1]);
    }
    mj_deleteData(d);
  }
}
#endif

TEST_CASE("mjcf reader: the task specs and the models agree", "[envs][mjcf]") {
  for (const auto& spec : bcpo::envs::all_tasks()) {
    INFO(spec.name);
    const TaskModel& model = bcpo::envs::task_model(spec.name);
    CHECK(model.actuators.size() == spec.act_dim);
    CHECK(model.timestep == spec.timestep);
    for (const auto& a : model.actuators) {
      CHECK(a.ctrlrange.low == Approx(spec.act_low));
      CHECK(a.ctrlrange.high == Approx(spec.act_high));
    }
  }
  // Hand-computed: Hopper's four capsules of density 1000.
  const double pi = 3.14159265358979323846;
  const auto capsule = [&](double r, double h) {
    return 1000 * pi * r * r * (2 * h + 4.0 / 3.0 * r);
  };
  const double hopper =
      capsule(0.05, 0.2) + capsule(0.05, 0.225) + capsule(0.04, 0.25) + capsule(0.06, 0.195);
  CHECK(bcpo::envs::task_model("hopper").total_mass() == Approx(hopper).epsilon(1e-12));
  CHECK(bcpo::envs::task_model("halfcheetah").total_mass() == Approx(14.0).epsilon(1e-12));
  CHECK_THROWS_WITH(bcpo::envs::task_model("hoper"), Contains("did you mean 'hopper'"));
}

TEST_CASE("mjcf reader: unsupported or malformed input names file and line", "[envs][mjcf]") {
  const std::string head = "<mujoco model=\"t\">\n<worldbody>\n";
  const std::string tail = "</worldbody>\n</mujoco>\n";
  const auto body = [&](const std::string& inner) {
    return head + "<body name=\"b\">\n" + inner + "</body>\n" + tail;
  };
  // A working minimum.
  const TaskModel ok = read_mjcf(body("<joint type=\"slide\"/>\n<geom size=\"0.1\"/>\n"), "m.xml");
  CHECK(ok.nq == 1);
  CHECK(ok.bodies.size() == 2);

  CHECK_THAT(error_of(body("<joint type=\"ball\"/>\n<geom size=\"0.1\"/>\n")),
             Contains("model.xml:4: <joint> joint type 'ball' is not supported"));
  CHECK_THAT(error_of(body("<geom type=\"mesh\" size=\"0.1\"/>\n")),
             Contains("model.xml:4: <geom> geom type 'mesh'"));
  CHECK_THAT(error_of(body("<site name=\"s\"/>\n<geom size=\"0.1\"/>\n")),
             Contains("model.xml:4: <site> <site> is not supported"));
  CHECK_THAT(error_of(body("<geom size=\"0.1\" solmix=\"1\"/>\n")),
             Contains("model.xml:4: <geom> attribute 'solmix' is not supported"));
  CHECK_THAT(error_of(body("<geom size=\"0.1x\"/>\n")),
             Contains("model.xml:4: <geom> attribute 'size': '0.1x' is not a finite number"));
  CHECK_THAT(error_of(body("<geom type=\"capsule\" size=\"0.1\"/>\n")),
             Contains("model.xml:4: <geom> a capsule without fromto needs size"));
  CHECK_THAT(error_of(body("<joint limited=\"true\"/>\n<geom size=\"0.1\"/>\n")),
             Contains("model.xml:4: <joint> limited=\"true\" needs a range"));
  CHECK_THAT(error_of(body("<geom size=\"0.1\" class=\"nope\"/>\n")),
             Contains("model.xml:4: <geom> unknown class 'nope'"));
  CHECK_THAT(error_of(body("<geom size=\"0.1\" fromto=\"0 0 0 0 0 0\" type=\"capsule\"/>\n")),
             Contains("model.xml:4: <geom> fromto has two equal end points"));
  CHECK_THAT(error_of(body("")), Contains("model.xml:3: <body name=\"b\"> has no mass"));
  CHECK_THAT(error_of(head + tail.substr(0, tail.find("</mujoco>")) + "<equality/>\n</mujoco>"),
             Contains("model.xml:4: <equality> <equality> is not part of the MJCF subset"));
  CHECK_THAT(
      error_of(head + "<body>\n<geom size=\"0.1\"/>\n</body>\n</worldbody>\n"
                      "<actuator><motor joint=\"j\" ctrlrange=\"-1 1\"/></actuator>\n</mujoco>"),
      Contains("model.xml:7: <motor> unknown joint 'j'"));
  CHECK_THAT(error_of("<mujoco><worldbody>"), Contains("model.xml:1: not well-formed XML"));
  CHECK_THAT(error_of("<robot/>"), Contains("model.xml:1: <robot> the root element must be"));
  CHECK_THAT(error_of(head + "<body>\n<joint/>\n<geom size=\"0.1\"/>\n</body>\n</worldbody>\n"
                             "<tendon>\n<fixed stiffness=\"1\"/>\n</tendon>\n</mujoco>"),
             Contains("model.xml:9: <fixed> attribute 'stiffness' is not supported"));
}
