extern "C" int ptzcal_test_answer(int x) { return 6 * x; }
