// Defined nowhere: the module links (shared objects may leave symbols undefined) but must not load.
extern "C" int ptzcal_test_defined_nowhere(int x);
extern "C" int ptzcal_test_forward(int x) { return ptzcal_test_defined_nowhere(x) + 1; }
