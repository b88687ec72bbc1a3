#include "training/stage1_flags.h"

#include "util/choice_flag.h"

namespace superncn {

void AddStage1Flags(CLI::App* app, Stage1Options* o) {
  app->add_option("--run_dir", o->run_dir, "Checkpoints and logs (resumes when present)")->required();
  app->add_option("--steps", o->steps)->capture_default_str();
  app->add_option("--batch_pairs", o->batch_pairs)->capture_default_str();
  app->add_option("--learning_rate", o->learning_rate)->capture_default_str();
  app->add_option("--domain_adaptation", o->domain_adaptation, "0: the ablation without the domain classifier")
      ->capture_default_str();
  // --reversal_weight: the name before it also weighted the confusion objective; the recorded commands use it.
  app->add_option("--domain_weight,--reversal_weight", o->domain_weight,
                  "Final weight of the domain objective on the encoder (either objective)")
      ->capture_default_str();
  app->add_option("--detector_weight", o->detector_weight, "Weight of the detector cross-entropy")
      ->capture_default_str();
  app->add_option("--descriptor_weight", o->descriptor_weight, "Weight of the 1/16 descriptor loss")
      ->capture_default_str();
  app->add_option("--fine_descriptor_weight", o->fine_descriptor_weight, "Weight of the 1/8 descriptor loss")
      ->capture_default_str();
  app->add_option("--epipolar_weight", o->epipolar_weight, "Factor on the multi-view pairs' epipolar descriptor losses")
      ->capture_default_str();
  AddChoiceFlag(app, "--domain_objective", &o->domain_objective, DomainObjectiveChoices(),
                "How the classifier pushes the encoder");
  app->add_option("--domain_steps", o->domain_steps, "Extra domain-classifier updates per step")->capture_default_str();
  app->add_option("--domain_learning_rate", o->domain_learning_rate)->capture_default_str();
  app->add_option("--domain_replay_size", o->domain_replay_size, "Recent images the adversary's extra steps draw from")
      ->capture_default_str();
  app->add_option("--domain_replay_batch", o->domain_replay_batch)->capture_default_str();
  app->add_option("--balanced_domain_loss", o->balanced_domain_loss, "Inverse-frequency weights in the domain loss")
      ->capture_default_str();
  app->add_option("--lr_decay_start", o->lr_decay_start, "Cosine decay from this step (0: constant)")
      ->capture_default_str();
  app->add_option("--lr_final_fraction", o->lr_final_fraction)->capture_default_str();
  app->add_option("--stem_channels", o->stem_channels)->capture_default_str();
  app->add_option("--batch_norm", o->batch_norm, "BatchNorm after every 3x3 conv (v7 on)")->capture_default_str();
  app->add_option("--freeze_batch_norm", o->freeze_batch_norm,
                  "BatchNorm in inference mode (a resumed run's statistics kept)")
      ->capture_default_str();
  AddChoiceFlag(app, "--descriptor_loss", &o->descriptor_loss, DescriptorLossChoices(),
                "Descriptor losses: nce (v2 on), hinge (v1)");
  app->add_option("--nce_temperature", o->nce_temperature)->capture_default_str();
  app->add_option("--checkpoint_every", o->checkpoint_every)->capture_default_str();
  app->add_option("--num_threads", o->num_threads)->capture_default_str();
  app->add_option("--seed", o->seed)->capture_default_str();
  app->add_option("--device", o->device)->capture_default_str();
  app->add_option("--init_model", o->init_model, "Model file whose feature network starts a new run (a fine-tune)");
  app->add_option("--train_keypoint_decoder_only", o->train_keypoint_decoder_only,
                  "Train the detector head alone on init_model's frozen encoder")
      ->capture_default_str();
  app->add_option("--max_seconds", o->max_seconds, "Stop (saved) after this wall time (0: no limit)")
      ->capture_default_str();
  app->add_option("--checkpoint_every_seconds", o->checkpoint_every_seconds)->capture_default_str();
}

}  // namespace superncn
