// hybridmap eval-reconstruction: accuracy and completeness of a mesh against a reference.

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "commands.h"
#include "hybridmap/eval/mask_files.h"
#include "hybridmap/eval/reconstruction_files.h"

namespace hybridmap {

void AddEvalReconstructionCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("eval-reconstruction",
                                 "Accuracy, completeness and F-score of an estimated mesh or cloud "
                                 "against a reference (JSON on stdout)");
  auto args = std::make_shared<ReconstructionFilesOptions>();
  auto output = std::make_shared<std::string>();
  cmd->add_option("--reference,-r", args->reference_path, "reference PLY (mesh or point cloud)")
      ->required();
  cmd->add_option("--estimate,-e", args->estimate_path, "estimated PLY (mesh or point cloud)")
      ->required();
  cmd->add_option("--threshold", args->eval.threshold_m,
                  "distance threshold for precision/recall/F-score (m)")
      ->capture_default_str();
  cmd->add_option("--sample-spacing", args->sample_spacing_m,
                  "sample mesh surfaces with this spacing (m); 0 = use the vertices")
      ->capture_default_str();
  cmd->add_option("--observed-by", args->observed_by,
                  "a sequence folder: score against the part of the reference its depth saw");
  cmd->add_option("--observed-tolerance", args->observed.tolerance_m,
                  "--observed-by: a reference point is seen within this of the depth (m)")
      ->capture_default_str();
  cmd->add_option("--align", args->align,
                  "move the estimate first: a JSON similarity (rotation, translation, scale) or "
                  "eval-trajectory's output (its se3_alignment)");
  cmd->add_option("--output,-o", *output, "also write the JSON to this file");
  cmd->callback([args, output, exit_code] {
    StatusOr<std::string> json = EvaluateReconstructionFiles(*args);
    if (!json.ok()) {
      *exit_code = Fail(json.status());
      return;
    }
    std::cout << *json << std::endl;
    if (!output->empty()) {
      std::FILE* f = std::fopen(output->c_str(), "w");
      if (f == nullptr || std::fputs(json->c_str(), f) < 0) {
        *exit_code = Fail(IoError("cannot write '" + *output + "'"));
        if (f != nullptr) std::fclose(f);
        return;
      }
      std::fclose(f);
    }
    *exit_code = 0;
  });
}

void AddEvalMasksCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand("eval-masks",
                                 "IoU, F1 and coverage of people masks against ground truth, per "
                                 "frame then averaged (JSON on stdout)");
  auto truth = std::make_shared<std::string>();
  auto estimate = std::make_shared<std::string>();
  cmd->add_option("--truth,-t", *truth,
                  "folder with the ground-truth frame-NNNNNN.mask.png (a sim sequence)")
      ->required();
  cmd->add_option("--estimate,-e", *estimate, "folder with the estimated masks of the same names")
      ->required();
  cmd->callback([truth, estimate, exit_code] {
    StatusOr<MaskFilesResult> r = EvaluateMaskFolders(*truth, *estimate);
    if (!r.ok()) {
      *exit_code = Fail(r.status());
      return;
    }
    std::cout << ToJson(*r) << std::endl;
    *exit_code = 0;
  });
}

}  // namespace hybridmap
