// endoddc_convert: torch.save checkpoints to safetensors weights, and inspection of tensor files.
#include <iostream>

#include <CLI/CLI.hpp>

#include "convert/convert_tool.h"

int main(int argc, char** argv) {
  CLI::App app{"Converts PyTorch torch.save checkpoints to endoddc safetensors weights and inspects tensor files.",
               "endoddc_convert"};
  endoddc::tools::ConvertRequest request;

  // Mode: convert.
  auto* input = app.add_option("--input", request.input, "torch.save checkpoint (plain dict or {'net': dict})")
                    ->check(CLI::ExistingFile);
  auto* output = app.add_option("--output", request.output, "safetensors file to write");
  auto* metadata = app.add_option("--metadata-json", request.metadata_json,
                                  "JSON file with the model options, stored as metadata 'model_options'")
                       ->check(CLI::ExistingFile);
  auto* model_options = app.add_option("--model-options", request.model_options_of,
                                       "model preset or YAML (config/model/*.yaml), stored as metadata 'model_options'");
  auto* average = app.add_option("--average", request.average,
                                 "more weight files of the same network: the output is the element-wise mean of --input and these")
                     ->check(CLI::ExistingFile);
  average->needs(input);
  model_options->excludes(metadata);
  input->needs(output);
  output->needs(input);
  metadata->needs(input);
  model_options->needs(input);
  // Mode: inspect.
  auto* inspect = app.add_option("--inspect", request.inspect, "print names, dtypes, shapes and metadata of a file")
                      ->check(CLI::ExistingFile);
  inspect->excludes(input)->excludes(output)->excludes(metadata)->excludes(model_options)->excludes(average);
  // Mode: list the parameters of a model configuration.
  bool list_parameters = false;
  std::string preset;
  auto* list = app.add_flag("--list-parameters", list_parameters,
                            "print `name<TAB>[shape]` for every parameter and buffer of --preset");
  auto* preset_option = app.add_option("--preset", preset, "model preset (paper, small, tiny) or model YAML file");
  list->needs(preset_option)->excludes(input)->excludes(output)->excludes(inspect);
  preset_option->needs(list);

  CLI11_PARSE(app, argc, argv);
  if (list_parameters) request.list_parameters_of = preset;
  return endoddc::tools::run_convert(request, std::cout, std::cerr);
}
