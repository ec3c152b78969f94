# Host tests of the logic (included by ../Makefile; paths relative to firmware/).
HOSTCXX ?= g++
HOST_SAN ?= -fsanitize=address,undefined -fno-sanitize-recover=undefined
# -Wconversion and -Wdouble-promotion: no silent narrowing and no double
# arithmetic that the AVR (double == float) would not do.
HOST_WARN := -Wall -Wextra -Werror -Wshadow -Wconversion -Wdouble-promotion \
             -Wfloat-conversion -Wcast-align
HOST_CXXFLAGS := -std=c++14 -O1 -g $(HOST_WARN) $(HOST_SAN) -Irwp $(RIG_CFLAGS)
# test-only code may use double freely
TEST_CXXFLAGS := -std=c++14 -O1 -g -Wall -Wextra -Werror $(HOST_SAN) -Irwp $(RIG_CFLAGS)

T := $(B)/test
TEST_SRC  := $(wildcard tests/*.cpp)
HOST_LOGIC_OBJ := $(patsubst rwp/src/%.cpp,$(T)/logic/%.o,$(LOGIC_SRC))
HOST_TEST_OBJ  := $(patsubst tests/%.cpp,$(T)/%.o,$(TEST_SRC))
VECTORS := $(T)/vectors.json

$(T)/logic/%.o: rwp/src/%.cpp $(LOGIC_HDR)
	@mkdir -p $(@D)
	$(HOSTCXX) $(HOST_CXXFLAGS) -c $< -o $@
$(T)/%.o: tests/%.cpp $(wildcard tests/*.h) $(LOGIC_HDR)
	@mkdir -p $(@D)
	$(HOSTCXX) $(TEST_CXXFLAGS) -c $< -o $@
$(T)/run_tests: $(HOST_LOGIC_OBJ) $(HOST_TEST_OBJ)
	$(HOSTCXX) $(HOST_SAN) -o $@ $^

# Parity vectors are produced by the pipeline's Python control code at test time.
PIPELINE_CONTROL := $(wildcard ../pipeline/control/*.py ../pipeline/estimate/*.py)
$(VECTORS): tests/gen_vectors.py rwp/generated_params.h rwp/rig_config.h $(PIPELINE_CONTROL)
	@mkdir -p $(@D)
	PYTHONPATH=.. $(PYTHON) tests/gen_vectors.py --header rwp/generated_params.h --config rwp/rig_config.h --params $(PARAMS) -o $@

# The logic also compiles warning-free for the AVR (16-bit int, 32-bit double
# = float): the firmware objects are built with -Werror, so depend on them.
test: $(T)/run_tests $(VECTORS) $(patsubst rwp/src/%.cpp,$(B)/rwp/%.o,$(LOGIC_SRC))
	$(T)/run_tests tests/golden_frames.json $(VECTORS)

golden:
	$(PYTHON) tests/gen_golden.py -o tests/golden_frames.json
