//! INS aided by GNSS on a manoeuvring vehicle, with GNSS outage and outliers, and the heading observer (being built).
