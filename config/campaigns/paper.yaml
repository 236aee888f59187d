# The paper's section 4 and Fig. 4 (filled in by the campaign runner).
name: paper
