#pragma once
// Losses with their gradients. Each returns the loss (a scalar, averaged over the batch as the
// comment says) and writes the gradient of that scalar with respect to its inputs. An optional
// per-sample weight vector (B) multiplies each sample's term before averaging over B (importance
// weights); nullptr means weight 1. The scalar and pointer parameters take no part in deducing T
// (std::type_identity_t), so a plain `nullptr` or a double literal can be passed for them.
#include <type_traits>

#include "bcpo/nn/tensor.hpp"

namespace bcpo::nn {

// mean over samples of sum over dims of (pred - target)^2 / dims: the elementwise mean when
// unweighted. pred, target: d x B. grad_pred: d x B.
template <typename T>
T mse_loss(const Matrix<T>& pred, const Matrix<T>& target, Matrix<T>& grad_pred,
           const std::type_identity_t<Vector<T>>* weights = nullptr);

// Huber (smooth L1 with threshold delta), elementwise mean like mse_loss.
template <typename T>
T huber_loss(const Matrix<T>& pred, const Matrix<T>& target, std::type_identity_t<T> delta,
             Matrix<T>& grad_pred, const std::type_identity_t<Vector<T>>* weights = nullptr);

// Gaussian negative log-likelihood of target under N(mean, exp(log_std)^2), summed over dims,
// averaged over samples (the decoder term of the KL bottleneck).
template <typename T>
T gaussian_nll_loss(const Matrix<T>& mean, const Matrix<T>& log_std, const Matrix<T>& target,
                    Matrix<T>& grad_mean, Matrix<T>& grad_log_std,
                    const std::type_identity_t<Vector<T>>* weights = nullptr);

// InfoNCE: logits S = anchors^T positives / temperature (B x B); row b's positive is column b,
// the other columns its negatives. Loss = mean over b of cross-entropy(softmax(S_b), b).
// log(B) - loss is the InfoNCE lower bound on the mutual information (in nats).
// anchors, positives: d x B. Also writes the logits (B x B, resized) and accuracy (fraction of
// rows whose largest logit is their positive) when the pointers are given. The B x B work space
// is a per-thread buffer reused across calls (allocated only when B grows); Eigen's matrix
// products themselves take heap blocking space once their panels pass 128 KiB.
template <typename T>
T info_nce_loss(const Matrix<T>& anchors, const Matrix<T>& positives,
                std::type_identity_t<T> temperature, Matrix<T>& grad_anchors,
                Matrix<T>& grad_positives, const std::type_identity_t<Vector<T>>* weights = nullptr,
                std::type_identity_t<T>* accuracy = nullptr,
                std::type_identity_t<Matrix<T>>* logits = nullptr);

}  // namespace bcpo::nn
