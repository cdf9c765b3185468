"""Policy optimization: task costs, training by backpropagation through rollouts of a pH
model, and evaluation of a trained controller on the true plant."""
