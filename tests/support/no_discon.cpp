// A shared library without the DISCON entry point: what loading the wrong file looks like.
extern "C" int not_a_turbine_controller() {
  return 0;
}
