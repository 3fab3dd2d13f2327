bdisp_add_test(test_tools SOURCES test_options.cpp test_commands.cpp test_house_rules.cpp LIBS bdisp::tools)
