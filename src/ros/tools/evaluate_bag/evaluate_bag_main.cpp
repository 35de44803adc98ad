// endoddc_evaluate_bag: endoddc_evaluate on rosbags (evaluate_bag_tool.h).
#include <iostream>

#include "evaluate_bag/evaluate_bag_tool.h"

int main(int argc, char** argv) { return endoddc_ros::evaluate_bag_main(argc, argv, std::cout, std::cerr); }
