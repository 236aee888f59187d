// The controller's CANopen master (canopen::Master, configured from the shipped drive file)
// against the emulated CiA 402 drive (canopen::DriveDevice) over an in-process wire, with a shaft
// J_s between them: the start-up reaches Operation enabled without torque, the commanded torque
// accelerates the shaft at torque/J_s as both quantisations (per-thousand torque, 0.001 min^-1
// speed) allow, and the clean stop leaves the drive switched on but disabled. The measured mode:
// a second drive, the generator, run by its own controller (local control) and only read by the
// master. Each unit is tested against the standard's frames on its own (tests/unit/canopen_*);
// this holds them together.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "wtsim/canopen/drive_device.hpp"
#include "wtsim/canopen/master.hpp"
#include "wtsim/config/drive_file.hpp"

namespace wtsim {
namespace {

constexpr std::int64_t kPeriodNs = 40'000'000;
constexpr double kJs = 0.72;

struct Session {
  Session() : master(make_master()), drive(make_drive()) {}

  static canopen::MasterConfig make_master() {
    canopen::MasterConfig mc;
    mc.nodes.push_back(config::load_drive_file(std::string(WTSIM_SOURCE_DIR) +
                                               "/config/drives/wtsim-emulated.yaml")
                           .plan);
    return mc;
  }
  static canopen::DriveDeviceConfig make_drive() {
    canopen::DriveDeviceConfig dc;
    dc.node_id = 1;
    dc.rated_torque_mnm = 100'000;  // as the drive file says (verify_rated_torque)
    return dc;
  }

  // Everything queued on either side reaches the other, until the wire is quiet.
  void exchange(std::int64_t t) {
    for (bool moved = true; moved;) {
      moved = false;
      can::Frame f;
      while (master.pop_frame(f)) {
        moved = true;
        ++frames_from_master;
        if (f.id == 0x080) drive.set_actual(speed, drive.torque_command_nm());  // sampled at SYNC
        drive.on_frame(f, t);
      }
      while (drive.pop(f)) {
        moved = true;
        master.on_frame(f, t);
      }
    }
  }

  // One 40 ms cycle: SYNC, TPDO, the command; then the shaft integrates the drive's torque.
  void cycle(std::int16_t target_permille) {
    master.begin_cycle(now);
    exchange(now);
    const std::int16_t t[1] = {target_permille};
    master.finish_cycle(t, now);
    exchange(now);
    drive.poll(now);
    master.poll(now);
    exchange(now);
    speed += drive.torque_command_nm() * 0.04 / kJs;
    now += kPeriodNs;
  }

  canopen::Master master;
  canopen::DriveDevice drive;
  std::int64_t now = 0;
  double speed = 0.0;
  int frames_from_master = 0;
};

TEST(CanopenSession, StartUpCycleAndCleanStop) {
  Session s;
  s.drive.power_on(s.now);
  for (can::Frame f; s.drive.pop(f);) {
  }  // its boot-up went out before the master was listening
  s.master.start(s.now);
  s.exchange(s.now);
  int cycles = 0;
  for (; cycles < 200 && !s.master.ready() && !s.master.failed(); ++cycles) {
    s.cycle(300);  // asked for from the start: nothing but 0 may reach the shaft before ready
    ASSERT_EQ(s.drive.torque_command_nm(), 0.0) << "cycle " << cycles;
  }
  ASSERT_FALSE(s.master.failed()) << canopen::describe(s.master.error());
  ASSERT_TRUE(s.master.ready());
  EXPECT_EQ(s.drive.nmt_state(), canopen::NmtState::kOperational);
  EXPECT_EQ(s.drive.statusword() & 0x6F, 0x27);  // Operation enabled
  EXPECT_EQ(s.speed, 0.0);

  // 250 per thousand of 100 N m: 25 N m from the SYNC after the RPDO, a = 25/J_s.
  const double w0 = s.speed;
  for (int k = 0; k < 50; ++k) s.cycle(250);
  EXPECT_DOUBLE_EQ(s.drive.torque_command_nm(), 25.0);
  const double a = 25.0 / kJs;
  EXPECT_NEAR(s.speed - w0, 50 * 0.04 * a, 2 * 0.04 * a);  // within the pipeline's cycle or two
  // The master's feedback: the speed in 0.001 min^-1, converted back to rad/s.
  const double unit = 2.0 * std::numbers::pi / 60.0 * 1e-3;
  const canopen::NodeFeedback& fb = s.master.feedback(0);
  ASSERT_TRUE(fb.valid);
  EXPECT_NEAR(fb.velocity_radps, s.speed, 0.04 * a + unit);  // sampled at this cycle's SYNC
  EXPECT_NEAR(fb.velocity_radps / unit, std::round(fb.velocity_radps / unit), 1e-6);
  EXPECT_NEAR(fb.torque_nm, 25.0, 0.1);

  // The clean stop: torque to zero, disable operation, shutdown: switched on but disabled.
  s.master.begin_stop(s.now);
  for (int k = 0; k < 100 && !s.master.stopped(); ++k) s.cycle(250);
  ASSERT_TRUE(s.master.stopped());
  EXPECT_EQ(s.drive.torque_command_nm(), 0.0);
  EXPECT_EQ(s.drive.statusword() & 0x6F, 0x21);  // Ready to switch on
  EXPECT_EQ(s.drive.nmt_state(), canopen::NmtState::kPreOperational);
}

// ---- the measured mode: a monitored generator run by its own controller ----

// The bench of the measured mode: the drive (node 1, commanded by the master in CST) and the
// generator (node 2, monitored: its own controller, the equipment under test, selects CST,
// enables it and sets its torque by local control) on one shaft, every frame reaching every
// other node. The master commands node 1 and reads node 2's torque actual value from its TPDO1.
struct Bench {
  Bench()
      : master(make_master()),
        motor(config::emulated_device_config(file("wtsim-emulated.yaml"), 16, 300)),
        generator(config::emulated_device_config(file("wtsim-emulated-generator.yaml"), 16, 300)) {
    generator.set_local_control(true, now);
  }

  static config::DriveFile file(const std::string& name) {
    return config::load_drive_file(std::string(WTSIM_SOURCE_DIR) + "/config/drives/" + name);
  }
  static canopen::MasterConfig make_master() {
    canopen::MasterConfig mc;  // the master is node 16
    mc.nodes.push_back(file("wtsim-emulated.yaml").plan);
    canopen::NodePlan g = file("wtsim-emulated-generator.yaml").plan;
    g.commanded = false;
    mc.nodes.push_back(g);
    return mc;
  }

  void power_on() {
    motor.power_on(now);
    generator.power_on(now);
    can::Frame f;
    while (motor.pop(f)) {
    }
    while (generator.pop(f)) {
    }  // the boot-ups went out before the master was listening
    ASSERT_TRUE(generator.local_mode(canopen::kModeCst, now));
  }

  void exchange(std::int64_t t) {
    for (bool moved = true; moved;) {
      moved = false;
      can::Frame f;
      while (master.pop_frame(f)) {
        moved = true;
        sent.push_back(f);
        if (f.id == 0x080) {  // both sample at the SYNC
          motor.set_actual(speed, motor.torque_command_nm());
          generator.set_actual(speed, generator.torque_command_nm());
        }
        motor.on_frame(f, t);
        generator.on_frame(f, t);
      }
      while (motor.pop(f)) {
        moved = true;
        master.on_frame(f, t);
        generator.on_frame(f, t);
      }
      while (generator.pop(f)) {
        moved = true;
        master.on_frame(f, t);
        motor.on_frame(f, t);
      }
    }
  }

  // The generator's own controller, on its own: once on, walks its drive to Operation enabled,
  // then commands its torque.
  void generator_controller() {
    if (generator_on && generator.local_enable(now))
      generator.local_command(0x000F, generator_permille, now);
  }

  void cycle(std::int16_t motor_permille) {
    generator_controller();
    master.begin_cycle(now);
    exchange(now);
    const std::int16_t t[2] = {motor_permille, 777};  // node 2's entry is ignored
    master.finish_cycle(t, now);
    exchange(now);
    motor.poll(now);
    generator.poll(now);
    master.poll(now);
    exchange(now);
    speed += (motor.torque_command_nm() + generator.torque_command_nm()) * 0.04 / kJs;
    now += kPeriodNs;
  }

  void start_up() {
    master.start(now);
    exchange(now);
    for (int k = 0; k < 200 && !master.ready() && !master.failed(); ++k) {
      cycle(300);
      ASSERT_EQ(motor.torque_command_nm(), 0.0) << "cycle " << k;
    }
    ASSERT_FALSE(master.failed()) << canopen::describe(master.error());
    ASSERT_TRUE(master.ready());
  }

  // Nothing the master sent was for node 2 but NMT, SDO (no 6060:00) and the SYNC.
  void expect_node2_never_commanded() const {
    for (const can::Frame& f : sent) {
      EXPECT_NE(f.id, 0x202u) << "an RPDO1 to the monitored node";
      if (f.id == 0x602) {
        EXPECT_FALSE(f.data[1] == 0x60 && f.data[2] == 0x60) << "0x6060 to the monitored node";
      }
    }
    EXPECT_EQ(generator.counters().rpdo_refused_local, 0u);
  }

  // The clean stop, with the generator still under its controller.
  void stop() {
    master.begin_stop(now);
    for (int k = 0; k < 100 && !master.stopped(); ++k) cycle(250);
    ASSERT_TRUE(master.stopped()) << canopen::describe(master.error());
    for (int k = 0; k < 10; ++k) cycle(250);  // the master's heartbeat goes on (poll)
  }

  canopen::Master master;
  canopen::DriveDevice motor;
  canopen::DriveDevice generator;
  std::int64_t now = 0;
  double speed = 0.0;
  bool generator_on = false;
  std::int16_t generator_permille = -100;  // -10 N m
  std::vector<can::Frame> sent;            // every frame from the master
};

TEST(CanopenSession, MeasuredModeReadyWithTheGeneratorDisabledThenEnabledByItsController) {
  Bench b;
  b.power_on();
  b.start_up();
  // Ready with node 2 in Switch on disabled: the start-up waits for its TPDO1 only.
  EXPECT_EQ(b.generator.drive_state(), canopen::DriveState::kSwitchOnDisabled);
  EXPECT_EQ(b.generator.nmt_state(), canopen::NmtState::kOperational);
  EXPECT_EQ(b.motor.statusword() & 0x6F, 0x27);
  ASSERT_TRUE(b.master.feedback(1).valid);
  EXPECT_EQ(b.master.feedback(1).statusword & 0x4F, 0x40);
  EXPECT_EQ(b.master.feedback(1).statusword & 0x0200, 0);  // bit 9: local control

  // Its controller enables it after kReady; the master reads its torque actual.
  b.generator_on = true;
  for (int k = 0; k < 10; ++k) b.cycle(250);
  EXPECT_EQ(b.generator.drive_state(), canopen::DriveState::kOperationEnabled);
  EXPECT_DOUBLE_EQ(b.generator.torque_command_nm(), -10.0);
  EXPECT_DOUBLE_EQ(b.motor.torque_command_nm(), 25.0);
  const canopen::NodeFeedback& g = b.master.feedback(1);
  EXPECT_TRUE(g.fresh);
  EXPECT_EQ(g.torque_permille, -100);
  EXPECT_DOUBLE_EQ(g.torque_nm, -10.0);
  EXPECT_EQ(b.master.status(1).drive_state, canopen::DriveState::kOperationEnabled);
  EXPECT_TRUE(b.master.ready());
  b.expect_node2_never_commanded();

  // The stop walks node 1 down and leaves node 2 operational, enabled, untouched.
  b.stop();
  EXPECT_EQ(b.motor.statusword() & 0x6F, 0x21);
  EXPECT_EQ(b.motor.nmt_state(), canopen::NmtState::kPreOperational);
  EXPECT_EQ(b.generator.nmt_state(), canopen::NmtState::kOperational);
  EXPECT_EQ(b.generator.drive_state(), canopen::DriveState::kOperationEnabled);
  EXPECT_DOUBLE_EQ(b.generator.torque_command_nm(), -10.0);
  EXPECT_EQ(b.generator.error_code(), 0);
  for (const can::Frame& f : b.sent) {
    if (f.id == 0x000 && f.data[0] == 0x80) {
      EXPECT_EQ(f.data[1], 1) << "pre-operational to node 2";
    }
  }
  b.expect_node2_never_commanded();
}

TEST(CanopenSession, MeasuredModeWithTheGeneratorEnabledBeforeTheStartUp) {
  Bench b;
  b.power_on();
  b.generator_on = true;
  for (int k = 0; k < 3; ++k) b.generator_controller();  // enabled while pre-operational
  ASSERT_EQ(b.generator.drive_state(), canopen::DriveState::kOperationEnabled);
  b.start_up();  // NMT reset communication in pre-operational: no fault, the drive state kept
  EXPECT_EQ(b.generator.drive_state(), canopen::DriveState::kOperationEnabled);
  EXPECT_EQ(b.generator.error_code(), 0);
  EXPECT_DOUBLE_EQ(b.master.feedback(1).torque_nm, -10.0);
  EXPECT_EQ(b.master.feedback(1).statusword & 0x6F, 0x27);

  // The shaft: 25 N m of the drive against 10 N m of the generator.
  for (int k = 0; k < 5; ++k) b.cycle(250);  // the drive's torque through the pipeline
  const double w0 = b.speed;
  for (int k = 0; k < 50; ++k) b.cycle(250);
  EXPECT_NEAR(b.speed - w0, 50 * 0.04 * 15.0 / kJs, 1e-9);
  EXPECT_DOUBLE_EQ(b.master.feedback(1).torque_nm, -10.0);
  b.expect_node2_never_commanded();

  b.stop();
  EXPECT_EQ(b.generator.nmt_state(), canopen::NmtState::kOperational);
  EXPECT_EQ(b.generator.drive_state(), canopen::DriveState::kOperationEnabled);
  EXPECT_EQ(b.generator.error_code(), 0);
}

}  // namespace
}  // namespace wtsim
