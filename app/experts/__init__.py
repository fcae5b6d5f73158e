"""What researchers add about experts' work: interview answers, tags on submissions, development time."""
