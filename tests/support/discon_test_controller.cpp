// A small Bladed-style (DISCON) turbine controller of the project's own, to test the interface
// apart from any real controller. Its input file (accINFILE) has one "key value" per line
// ('#' starts a comment):
//
//   k            T = min(k w^2, rated_torque), w the generator speed (record 20)
//   rated_torque N m
//   ref_speed    the pitch loop's reference (rad/s)
//   kp, ki, kk   pitch = GK (kp e + ki I), e = w - ref_speed, I its integral (record 3's
//                interval), I >= 0, GK = 1 / (1 + pitch / kk), pitch within [0, pi/2] rad
//   fail_init    1: report failure at the first call (status 0)
//   fail_after   a time (s, record 2) from which every call reports failure; < 0: never
//   warn         1: report a warning (aviFAIL 1) on every call
//
// It checks the record as the Bladed manual defines it, and fails with the reason otherwise:
// record 10 (pitch actuator) 0, record 28 (pitch control) 0, record 61 (blades) 3, record 129
// (the record's size) at least 129, record 50 (the in-file's length with its NUL) that of the
// string. Demands: record 45 (collective pitch, rad), 47 (generator torque, N m).
#include <cmath>
#include <cstdio>
#include <cstring>

namespace {

double k = 0.0, rated_torque = 1e300, ref_speed = 1e300, kp = 0.0, ki = 0.0, kk = 1e300;
int fail_init = 0, warn = 0;
double fail_after = -1.0;
double integral = 0.0, last_pitch = 0.0;

void say(char* msg, int max, const char* text) {
  if (max <= 0) return;
  strncpy(msg, text, (size_t)max);
  msg[max - 1] = '\0';
}

int read_infile(const char* path, char* msg, int max) {
  FILE* f = std::fopen(path, "r");
  if (f == nullptr) {
    char text[512];
    snprintf(text, sizeof text, "discon_test: cannot read its input file '%s'", path);
    say(msg, max, text);
    return -1;
  }
  char line[256];
  while (std::fgets(line, sizeof line, f) != nullptr) {
    char key[64];
    double v = 0.0;
    if (line[0] == '#' || sscanf(line, "%63s %lf", key, &v) != 2) continue;
    if (strcmp(key, "k") == 0)
      k = v;
    else if (strcmp(key, "rated_torque") == 0)
      rated_torque = v;
    else if (strcmp(key, "ref_speed") == 0)
      ref_speed = v;
    else if (strcmp(key, "kp") == 0)
      kp = v;
    else if (strcmp(key, "ki") == 0)
      ki = v;
    else if (strcmp(key, "kk") == 0)
      kk = v;
    else if (strcmp(key, "fail_init") == 0)
      fail_init = (int)v;
    else if (strcmp(key, "fail_after") == 0)
      fail_after = v;
    else if (strcmp(key, "warn") == 0)
      warn = (int)v;
  }
  fclose(f);
  return 0;
}

}  // namespace

extern "C" void DISCON(float* avrSWAP, int* aviFAIL, const char* accINFILE, char* avcOUTNAME,
                       char* avcMSG) {
  (void)avcOUTNAME;
  const int status = (int)lroundf(avrSWAP[0]);
  const double time = avrSWAP[1], dt = avrSWAP[2], pitch = avrSWAP[3];
  const double speed = avrSWAP[19];
  const int max = (int)lroundf(avrSWAP[48]);
  *aviFAIL = 0;
  if (status < 0) return;  // the last call
  if ((int)lroundf(avrSWAP[128]) < 129 || (int)lroundf(avrSWAP[9]) != 0 ||
      (int)lroundf(avrSWAP[27]) != 0 || (int)lroundf(avrSWAP[60]) != 3 ||
      (int)lroundf(avrSWAP[49]) != (int)strlen(accINFILE) + 1) {
    say(avcMSG, max, "discon_test: the record is not as the Bladed manual defines it");
    *aviFAIL = -1;
    return;
  }
  if (status == 0) {
    if (read_infile(accINFILE, avcMSG, max) != 0) {
      *aviFAIL = -1;
      return;
    }
    if (fail_init) {
      say(avcMSG, max, "discon_test: told to fail at initialisation (fail_init 1)");
      *aviFAIL = -1;
      return;
    }
    integral = 0.0;
    last_pitch = pitch;
  }
  if (fail_after >= 0.0 && time >= fail_after) {
    char text[128];
    snprintf(text, sizeof text, "discon_test: told to fail from t = %g s (fail_after)", fail_after);
    say(avcMSG, max, text);
    *aviFAIL = -1;
    return;
  }
  const double torque = fmin(k * speed * speed, rated_torque);
  const double err = speed - ref_speed;
  if (status != 0) integral = fmax(0.0, integral + err * dt);
  const double gk = 1.0 / (1.0 + last_pitch / kk);
  double demand = gk * (kp * err + ki * integral);
  demand = fmin(fmax(demand, 0.0), 1.5707963267948966);
  last_pitch = demand;
  avrSWAP[44] = (float)demand;
  avrSWAP[46] = (float)torque;
  if (warn) {
    say(avcMSG, max, "discon_test: a warning (warn 1)");
    *aviFAIL = 1;
  }
}
