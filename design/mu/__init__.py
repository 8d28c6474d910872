"""The design of the noise probability mu: nominal, robust, several plants, Gilbert-Elliott."""
