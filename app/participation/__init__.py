"""The participant's way through a study: joining, consent, demographics and the page flow."""
