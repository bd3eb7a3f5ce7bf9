#pragma once
// A lower bound on I(C; Z) from windows the encoder never trained on (seed, section 5: the
// sufficiency check). The classifier q(c | z) is a Gaussian one over the context bins, fit on the
// encodings it is given as training windows (EncoderSchedule gives it four fifths of the
// held-out episodes and scores the fifth, in 5 folds): centroids m_j (the mean of mu per bin), one
// pooled isotropic variance s^2, priors p_j (the bins' training frequencies); on the held-out
// encodings the Barber-Agakov bound
//     I(C; Z) >= H(C) + E[log q(c | z)],   q_tau(j | z) = softmax_j(log p_j - tau ||z - m_j||^2 / 2
//     s^2)
// holds for every q. Its inverse temperature tau is fit on the held-out windows (one parameter:
// the bound is concave in tau), so an over-confident classifier, one that a few windows far from
// their centroid would cost tens of nats each, is tempered instead of read as no information:
// tau = 0 is the prior alone (a bound of about 0), tau = 1 today's in-sample classifier, and the
// maximum is at least either. H(C) is the held-out bins' empirical entropy; the result is in
// [0, H(C)].
#include <Eigen/Core>

namespace bcpo {

struct SufficiencyEstimate {
  double mi = 0;             // nats, in [0, entropy]
  double entropy = 0;        // H(C) of the held-out bins, nats
  double accuracy = 0;       // held-out windows whose nearest centroid is their own bin
  double temperature = 1;    // the tau that maximised the bound
  double cross_entropy = 0;  // E[-log q(c | z)] over the scored windows at that tau, nats
};

class HeldOutMiEstimator {
 public:
  // `train_means`, `heldout_means`: one column of mu per window; bins in [0, num_bins). Bins
  // with no training window get no class. Returns zeros when either set is empty.
  SufficiencyEstimate operator()(const Eigen::MatrixXf& train_means,
                                 const Eigen::VectorXi& train_bins,
                                 const Eigen::MatrixXf& heldout_means,
                                 const Eigen::VectorXi& heldout_bins, int num_bins);

 private:
  // Mean cross-entropy at the true bin over the held-out windows at inverse temperature tau.
  double cross_entropy(double tau) const;

  Eigen::MatrixXd centroids_;
  Eigen::VectorXd log_priors_;
  Eigen::MatrixXd scaled_distances_;  // ||z - m_j||^2 / 2 s^2, bins x held-out windows
  Eigen::VectorXi heldout_bins_;
  Eigen::ArrayXd logits_;
};

}  // namespace bcpo
