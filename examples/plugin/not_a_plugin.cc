// A shared library without vical's entry point.
extern "C" int some_other_function() { return 42; }
